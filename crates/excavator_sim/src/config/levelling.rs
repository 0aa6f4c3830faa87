//! Owns `[levelling]`: the paper's levelling operation (the tooth tip along a horizontal line at `grade_z` from
//! `x_start` to `x_end`, the bucket angle held), its schema, and the wording of the error when the configuration
//! puts that path out of the arm's reach.

use super::schema::{section, Bound};
use crate::error::{Result, SimError};

/// m: positions of the path, the same extent as the machine's pins.
const POSITION: Bound = Bound::Range(-20.0, 20.0);
/// deg: the bucket angle, a full turn either way, as the joint limits.
const BUCKET_ANGLE: Bound = Bound::Range(-360.0, 360.0);
/// s: a pass from a millisecond to nearly three hours (the paper's 10 s).
const DURATION: Bound = Bound::Positive(1e-3, 1e4);

section! {
    /// The paper's levelling operation: the tooth tip moves along the horizontal line z = grade_z from x_start
    /// to x_end with the bucket angle phi = theta1 + theta2 + theta3 held, on a quintic (minimum-jerk) time law
    /// from rest to rest.
    pub struct Levelling {
        /// ground height before the cut
        pub ground_z: f64 = number("m", POSITION),
        /// height of the tooth path (the finished grade)
        pub grade_z: f64 = number("m", POSITION),
        /// tip position at the start of the pass
        pub x_start: f64 = number("m", POSITION),
        /// tip position at the end of the pass
        pub x_end: f64 = number("m", POSITION),
        /// bucket angle held along the pass
        pub phi_deg: f64 = number("deg", BUCKET_ANGLE),
        /// duration of the pass
        pub duration: f64 = number("s", DURATION),
    }
}

/// The keys that place the levelling path, and those that bound what the arm reaches.
const PATH_KEYS: &str = "levelling.x_start, levelling.x_end, levelling.grade_z, levelling.phi_deg";
const REACH_KEYS: &str =
    "links.boom.length, links.stick.length, links.bucket.length, joint_limits_deg.theta1..theta3";

impl Levelling {
    /// A pass that cuts: the grade below the ground (a path at or above it would level nothing, and every error
    /// of the study would be measured in air), and a pass that moves.
    pub(crate) fn validate(&self) -> Result<()> {
        if self.grade_z >= self.ground_z {
            return Err(SimError::config(
                "levelling.grade_z",
                format!(
                    "must be below levelling.ground_z ({} m) so that the pass cuts, got {} m",
                    self.ground_z, self.grade_z
                ),
            ));
        }
        if self.x_start == self.x_end {
            return Err(SimError::config(
                "levelling.x_end",
                format!(
                    "must differ from levelling.x_start ({} m), got {} m",
                    self.x_start, self.x_end
                ),
            ));
        }
        Ok(())
    }

    /// A kinematics error met on the levelling path, naming the configuration keys involved; other errors pass.
    pub fn out_of_reach(error: SimError) -> SimError {
        match error {
            SimError::Kinematics(message) => SimError::Kinematics(format!(
                "the levelling path is out of reach: {message} (the path is set by {PATH_KEYS}; the reach by \
                 {REACH_KEYS})"
            )),
            other => other,
        }
    }
}
