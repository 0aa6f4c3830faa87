//! Owns the machine's geometry and masses: `[machine]`, `[links.*]`, `[joint_limits_deg]` and `[cylinders.*]`
//! (the sections of the reference machine, `boreks2201.toml`), their schema and the checks between their fields,
//! and `Joints`, the table of one value per joint that the links, the cylinders and the paper's Table 1 are.

use serde::{Deserialize, Serialize};

use super::schema::{section, table, Bound, Field, Key};
use crate::error::{Result, SimError};

// Bounds. They catch slips of units and signs, not unusual machines: each is far outside the reference machine
// (links of 0.85-2.7 m, 170-480 kg, bores of 90-110 mm) yet keeps the numerics finite.

/// m: pin coordinates and reach. Twenty metres is several times this machine's 5.35 m of links; a larger
/// coordinate is a value in millimetres.
const REACH: f64 = 20.0;
/// m: the shortest link, bucket width or stroke that is still a link (below it, a value in metres meant as mm).
const SHORT: f64 = 0.05;
/// kg: a 100 t link, two orders above this machine's boom.
const MASS_MAX: f64 = 1e5;
/// kg m^2: inertias about the centre of mass, from a gram-scale part to a 100 t link of 3 m radius of gyration.
const INERTIA: Bound = Bound::Positive(1e-6, 1e6);
/// m: piston bores up to 2 m, twenty times this machine's; a rod of at least 0.1 mm.
const BORE: Bound = Bound::Positive(1e-3, 2.0);
const ROD: Bound = Bound::Positive(1e-4, 2.0);
/// m: pin-to-pin cylinder lengths, [min, max].
const STROKE: Bound = Bound::Interval(1e-3, REACH);
/// m: the four-bar's rocker and link.
const FOUR_BAR: Bound = Bound::Positive(1e-3, 10.0);
/// deg: joint limits; a full turn either way.
const JOINT_RANGE: Bound = Bound::Interval(-360.0, 360.0);
/// m: pin and centre-of-mass coordinates, within the reach.
const COORDINATE: Bound = Bound::Range(-REACH, REACH);
/// m: a 5 m cutting edge, nearly seven times this bucket's 0.75 m (the widest ditching buckets are about 3 m).
const BUCKET_WIDTH: Bound = Bound::Positive(SHORT, 5.0);
/// m^3: from a litre to 10 m^3, forty times this bucket's 0.25 m^3 (mining shovels' buckets are of that order).
const BUCKET_CAPACITY: Bound = Bound::Positive(1e-3, 10.0);
/// m: the foot pin at most 10 m above the ground, nine times this machine's 1.10 m.
const PIN_HEIGHT: Bound = Bound::Range(0.0, 10.0);
/// m: a link from the shortest that is still one to the reach.
const LENGTH: Bound = Bound::Positive(SHORT, REACH);
/// kg: a link from a gram to a 100 t link.
const MASS: Bound = Bound::Positive(1e-3, MASS_MAX);

section! {
    /// The machine as a whole.
    pub struct Machine {
        /// what the machine is called (reports only)
        pub name: String = text(&[]),
        /// width of the bucket's cutting edge
        pub bucket_width: f64 = number("m", BUCKET_WIDTH),
        /// heaped bucket capacity
        pub bucket_capacity: f64 = number("m^3", BUCKET_CAPACITY),
        /// height of the boom foot pin above the ground
        pub boom_pin_height: f64 = number("m", PIN_HEIGHT),
    }
}

/// One value per joint of the arm, by the joint's name; the bucket's may be of its own kind (its cylinder drives a
/// four-bar). The links, the cylinders and the paper's Table 1 are such tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joints<T, B = T> {
    pub boom: T,
    pub stick: T,
    pub bucket: B,
}

impl<T: Field, B: Field> Field for Joints<T, B> {}

/// The schema of a [`Joints`] table: `boom`, `stick` and `bucket` documented by `docs`, the first two with the keys
/// `keys`, the bucket with `bucket`.
pub(super) const fn joint_keys(
    docs: [&'static str; 3],
    keys: &'static [Key],
    bucket: &'static [Key],
) -> [Key; 3] {
    [
        table("boom", docs[0], keys),
        table("stick", docs[1], keys),
        table("bucket", docs[2], bucket),
    ]
}

/// The three rigid links.
pub type Links = Joints<Link>;

impl Links {
    pub const KEYS: &'static [Key] = &joint_keys(
        [
            "The boom: foot pin O to stick pin A.",
            "The stick: pin A to bucket pin L.",
            "The bucket: pin L to tooth tip M.",
        ],
        Link::KEYS,
        Link::KEYS,
    );
}

/// The schema of `[links]`.
pub(super) const LINKS: Key = table(
    "links",
    "The three rigid links. Each link's frame has its origin at the proximal pin and x towards the distal pin.",
    Links::KEYS,
);

section! {
    /// One rigid link; its frame has the origin at the proximal pin and x towards the distal pin.
    pub struct Link {
        /// proximal pin to distal pin (bucket: pin to tooth tip)
        pub length: f64 = number("m", LENGTH),
        /// mass of the link
        pub mass: f64 = number("kg", MASS),
        /// centre of mass (x, z) in the link frame
        pub com: [f64; 2] = number("m", COORDINATE),
        /// moment of inertia about the centre of mass, axis normal to the plane
        pub inertia_com: f64 = number("kg m^2", INERTIA),
    }
}

section! {
    /// Joint stops, [min, max] in degrees.
    pub struct JointLimitsDeg {
        /// boom angle, absolute, from +x
        pub theta1: [f64; 2] = number("deg", JOINT_RANGE),
        /// stick angle relative to the boom
        pub theta2: [f64; 2] = number("deg", JOINT_RANGE),
        /// bucket angle relative to the stick
        pub theta3: [f64; 2] = number("deg", JOINT_RANGE),
    }
}

/// The cylinders: boom and stick, and the bucket's with its four-bar.
pub type Cylinders = Joints<Cylinder, BucketCylinder>;

impl Cylinders {
    pub const KEYS: &'static [Key] = &joint_keys(
        [
            "Boom cylinder: slew frame to boom.",
            "Stick cylinder: boom to stick.",
            "Bucket cylinder and its four-bar: G on the stick -> H; rocker J-H pivots on the stick at J; link H-K \
             joins H to the bucket at K.",
        ],
        Cylinder::KEYS,
        BucketCylinder::KEYS,
    );
}

/// The schema of `[cylinders]`.
pub(super) const CYLINDERS: Key = table(
    "cylinders",
    "The cylinders, force elements along the line between their pins.",
    Cylinders::KEYS,
);

section! {
    /// A cylinder between two pins: `base` on the parent side, `rod` on the driven link.
    pub struct Cylinder {
        /// base pin, in the parent's frame (boom cylinder: the world)
        pub base: [f64; 2] = number("m", COORDINATE),
        /// rod pin, in the driven link's frame
        pub rod: [f64; 2] = number("m", COORDINATE),
        /// piston diameter
        pub bore: f64 = number("m", BORE),
        /// rod diameter, smaller than the bore
        pub rod_diameter: f64 = number("m", ROD),
        /// pin-to-pin length, [min, max]
        pub length_range: [f64; 2] = number("m", STROKE),
    }
}

section! {
    /// The bucket cylinder and its four-bar (G on the stick -> H; rocker J-H; link H-K to the bucket).
    pub struct BucketCylinder {
        /// cylinder base pin G, in the stick's frame
        pub base: [f64; 2] = number("m", COORDINATE),
        /// rocker pivot J, in the stick's frame
        pub rocker_pivot: [f64; 2] = number("m", COORDINATE),
        /// rocker |J-H|
        pub rocker_length: f64 = number("m", FOUR_BAR),
        /// link |H-K|
        pub link_length: f64 = number("m", FOUR_BAR),
        /// link pin K, in the bucket's frame
        pub bucket_pin: [f64; 2] = number("m", COORDINATE),
        /// piston diameter
        pub bore: f64 = number("m", BORE),
        /// rod diameter, smaller than the bore
        pub rod_diameter: f64 = number("m", ROD),
        /// pin-to-pin length G-H, [min, max]
        pub length_range: [f64; 2] = number("m", STROKE),
    }
}

impl Cylinders {
    /// A rod thinner than its bore (each is range-checked by the schema).
    pub(crate) fn validate(&self) -> Result<()> {
        bore_above_rod("cylinders.boom", self.boom.bore, self.boom.rod_diameter)?;
        bore_above_rod("cylinders.stick", self.stick.bore, self.stick.rod_diameter)?;
        bore_above_rod(
            "cylinders.bucket",
            self.bucket.bore,
            self.bucket.rod_diameter,
        )
    }
}

fn bore_above_rod(key: &str, bore: f64, rod: f64) -> Result<()> {
    if rod >= bore {
        return Err(SimError::config(
            format!("{key}.rod_diameter"),
            format!("must be smaller than {key}.bore ({bore}), got {rod}"),
        ));
    }
    Ok(())
}
