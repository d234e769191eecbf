//! Piston skirt tribodynamics: the average Reynolds equation with Patir–Cheng flow
//! factors and Greenwood–Tripp asperity contact on the skirt (`lubrication`), coupled to a
//! planar crank–rod–piston multibody model in Cartesian coordinates with Lagrange
//! multipliers and Baumgarte stabilisation (`multibody`), wired together in `model`
//! and exported as an FMI 2.0 Co-Simulation FMU by `fmi2`.
//!
//! `lubrication` and `multibody` know nothing of FMI; `fmi2` knows nothing of physics.

pub mod cli;
pub mod elastic;
pub mod fmi2;
pub mod fmu;
pub mod gas;
pub mod geometry;
pub mod lubrication;
pub mod model;
pub mod multibody;
pub mod params;
pub mod report;
pub mod simulation;
pub mod skirt;
pub mod sweep;
