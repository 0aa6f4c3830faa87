//! Owns the machine's geometry and masses: `[machine]`, `[links.*]`, `[joint_limits_deg]` and `[cylinders.*]`
//! (the sections of the reference machine, `boreks2201.toml`), their schema and the checks between their fields.

use serde::{Deserialize, Serialize};

use super::fixed;
use super::schema::{number, table, text, Bound, Key};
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
const COORDINATE: Bound = Bound::Range(-REACH, REACH);

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    pub name: String,
    pub bucket_width: f64,
    pub bucket_capacity: f64,
    pub boom_pin_height: f64,
}

#[rustfmt::skip]
pub const MACHINE: Key = table(
    "machine",
    "The machine as a whole.",
    &[
        text("name", &[], "what the machine is called (reports only)"),
        number(
            "bucket_width",
            "m",
            Bound::Positive(SHORT, 5.0),
            "width of the bucket's cutting edge",
        ),
        number("bucket_capacity", "m^3", Bound::Positive(1e-3, 10.0), "heaped bucket capacity"),
        number(
            "boom_pin_height",
            "m",
            Bound::Range(0.0, 10.0),
            "height of the boom foot pin above the ground",
        ),
    ],
);

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Links {
    pub boom: Link,
    pub stick: Link,
    pub bucket: Link,
}

/// One rigid link; its frame has the origin at the proximal pin and x towards the distal pin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    pub length: f64,
    pub mass: f64,
    #[serde(deserialize_with = "fixed")]
    pub com: [f64; 2],
    pub inertia_com: f64,
}

#[rustfmt::skip]
const LINK: &[Key] = &[
    number(
        "length",
        "m",
        Bound::Positive(SHORT, REACH),
        "proximal pin to distal pin (bucket: pin to tooth tip)",
    ),
    number("mass", "kg", Bound::Positive(1e-3, MASS_MAX), "mass of the link"),
    number("com", "m", COORDINATE, "centre of mass (x, z) in the link frame"),
    number(
        "inertia_com",
        "kg m^2",
        INERTIA,
        "moment of inertia about the centre of mass, axis normal to the plane",
    ),
];

#[rustfmt::skip]
pub const LINKS: Key = table(
    "links",
    "The three rigid links. Each link's frame has its origin at the proximal pin and x towards the distal pin.",
    &[
        table("boom", "The boom: foot pin O to stick pin A.", LINK),
        table("stick", "The stick: pin A to bucket pin L.", LINK),
        table("bucket", "The bucket: pin L to tooth tip M.", LINK),
    ],
);

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimitsDeg {
    #[serde(deserialize_with = "fixed")]
    pub theta1: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub theta2: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub theta3: [f64; 2],
}

#[rustfmt::skip]
pub const JOINT_LIMITS: Key = table(
    "joint_limits_deg",
    "Joint stops, [min, max] in degrees.",
    &[
        number("theta1", "deg", JOINT_RANGE, "boom angle, absolute, from +x"),
        number("theta2", "deg", JOINT_RANGE, "stick angle relative to the boom"),
        number("theta3", "deg", JOINT_RANGE, "bucket angle relative to the stick"),
    ],
);

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cylinders {
    pub boom: Cylinder,
    pub stick: Cylinder,
    pub bucket: BucketCylinder,
}

/// A cylinder between two pins: `base` on the parent side, `rod` on the driven link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cylinder {
    #[serde(deserialize_with = "fixed")]
    pub base: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub rod: [f64; 2],
    pub bore: f64,
    pub rod_diameter: f64,
    #[serde(deserialize_with = "fixed")]
    pub length_range: [f64; 2],
}

#[rustfmt::skip]
const CYLINDER: &[Key] = &[
    number("base", "m", COORDINATE, "base pin, in the parent's frame (boom cylinder: the world)"),
    number("rod", "m", COORDINATE, "rod pin, in the driven link's frame"),
    number("bore", "m", BORE, "piston diameter"),
    number("rod_diameter", "m", ROD, "rod diameter, smaller than the bore"),
    number("length_range", "m", STROKE, "pin-to-pin length, [min, max]"),
];

/// The bucket cylinder and its four-bar (G on the stick -> H; rocker J-H; link H-K to the bucket).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BucketCylinder {
    #[serde(deserialize_with = "fixed")]
    pub base: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub rocker_pivot: [f64; 2],
    pub rocker_length: f64,
    pub link_length: f64,
    #[serde(deserialize_with = "fixed")]
    pub bucket_pin: [f64; 2],
    pub bore: f64,
    pub rod_diameter: f64,
    #[serde(deserialize_with = "fixed")]
    pub length_range: [f64; 2],
}

#[rustfmt::skip]
const BUCKET_CYLINDER: &[Key] = &[
    number("base", "m", COORDINATE, "cylinder base pin G, in the stick's frame"),
    number("rocker_pivot", "m", COORDINATE, "rocker pivot J, in the stick's frame"),
    number("rocker_length", "m", FOUR_BAR, "rocker |J-H|"),
    number("link_length", "m", FOUR_BAR, "link |H-K|"),
    number("bucket_pin", "m", COORDINATE, "link pin K, in the bucket's frame"),
    number("bore", "m", BORE, "piston diameter"),
    number("rod_diameter", "m", ROD, "rod diameter, smaller than the bore"),
    number("length_range", "m", STROKE, "pin-to-pin length G-H, [min, max]"),
];

#[rustfmt::skip]
pub const CYLINDERS: Key = table(
    "cylinders",
    "The cylinders, force elements along the line between their pins.",
    &[
        table("boom", "Boom cylinder: slew frame to boom.", CYLINDER),
        table("stick", "Stick cylinder: boom to stick.", CYLINDER),
        table(
            "bucket",
            "Bucket cylinder and its four-bar: G on the stick -> H; rocker J-H pivots on the stick at J; \
             link H-K joins H to the bucket at K.",
            BUCKET_CYLINDER,
        ),
    ],
);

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
