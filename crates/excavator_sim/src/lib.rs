//! `excavator_sim`: the nonlinear planar backhoe of the Boreks 2201 (rapier multibody arm, hydraulic cylinders,
//! soil cutting forces, sensor noise) and the closed-loop runner. This file only declares modules and re-exports.

// The numerics index the three joints and their parallel arrays (q, qd, moment arms, forces) by joint number;
// `for i in 0..3` over several arrays reads better than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod arm;
pub mod config;
pub mod controller;
pub mod coordination;
pub mod delay;
pub mod design;
pub mod dynamics;
pub mod error;
pub mod hydraulics;
pub mod kinematics;
pub mod linkage;
pub mod lqi;
pub mod noise;
pub mod plant;
pub mod runner;
pub mod soil;
pub mod stall;
pub mod trajectory;
pub mod uncertainty;
pub mod urdf;

pub use config::Config;
pub use controller::{Controller, ControllerSpec};
pub use error::{Result, SimError};
pub use plant::{Plant, PlantState};
pub use runner::{run, run_batch, RunOptions, RunResult};
pub use trajectory::Reference;
