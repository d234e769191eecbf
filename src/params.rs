//! The model's parameter set: one table that names every parameter, its unit, its
//! allowed range and its start value (the reference engine of DESIGN.md §6).
//!
//! The same table serves the FMU (value references, modelDescription.xml), the CLI
//! (`--set NAME=VALUE`) and the docs. Values are SI; display units are only labels.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a parameter value was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// No parameter has this name.
    #[error("unknown parameter '{0}'")]
    Unknown(String),
    /// The value is NaN or infinite.
    #[error("parameter '{name}' must be finite, got {value}; the allowed range is [{min}, {max}] {unit}")]
    NotFinite {
        name: &'static str,
        value: f64,
        unit: &'static str,
        min: f64,
        max: f64,
    },
    /// The value lies outside the allowed range.
    #[error(
        "parameter '{name}' = {value} {unit} is outside the allowed range [{min}, {max}] {unit}"
    )]
    OutOfRange {
        name: &'static str,
        value: f64,
        unit: &'static str,
        min: f64,
        max: f64,
    },
    /// An Integer parameter was given a non-integral value.
    #[error("parameter '{name}' is an Integer, got {value}; the allowed range is [{min}, {max}]")]
    NotInteger {
        name: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    /// A Boolean parameter was given something other than 0 or 1.
    #[error("parameter '{name}' is a Boolean (0 = false, 1 = true), got {value}")]
    NotBoolean { name: &'static str, value: f64 },
    /// Values that are each in range but inconsistent together.
    #[error("inconsistent parameters: {0}")]
    Inconsistent(String),
    /// A value given as text could not be read as a number.
    #[error("parameter '{name}': cannot read '{text}' as a number")]
    Parse { name: String, text: String },
}

/// Whether an importer may change a parameter after initialization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Tunability {
    /// Fixed after initialization (FMI variability="fixed").
    Fixed,
    /// May be changed between communication steps (FMI variability="tunable").
    Tunable,
}

/// Value type of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ParamKind {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2Boolean, stored as 0 (false) or 1 (true).
    Boolean,
}

/// Description of one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// Name, exactly as in modelDescription.xml.
    pub name: &'static str,
    /// SI unit (FMI unit name).
    pub unit: &'static str,
    /// Unit engineers read it in, if different (FMI displayUnit).
    pub display_unit: Option<&'static str>,
    /// Real or Integer.
    pub kind: ParamKind,
    /// Fixed or tunable.
    pub tunability: Tunability,
    /// Start value (reference engine), SI.
    pub start: f64,
    /// Smallest allowed value, SI (inclusive).
    pub min: f64,
    /// Largest allowed value, SI (inclusive).
    pub max: f64,
    /// One-line meaning.
    pub description: &'static str,
}

macro_rules! parameters {
    ($( $field:ident : $name:literal, $kind:ident, $tun:ident, $unit:literal, $disp:expr,
        $start:expr, [$min:expr, $max:expr], $desc:literal; )*) => {
        /// All model parameters, SI units. `Default` is the reference engine.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(rename_all = "camelCase", deny_unknown_fields, default)]
        pub struct Parameters {
            $( #[doc = $desc] #[doc = concat!("[", $unit, "]")] pub $field: f64, )*
        }

        impl Default for Parameters {
            fn default() -> Self {
                Self { $( $field: $start, )* }
            }
        }

        /// The parameter table, in value-reference order.
        pub const PARAMETERS: &[ParamSpec] = &[
            $( ParamSpec {
                name: $name, unit: $unit, display_unit: $disp, kind: ParamKind::$kind,
                tunability: Tunability::$tun, start: $start, min: $min, max: $max,
                description: $desc,
            }, )*
        ];

        impl Parameters {
            /// Value by table index.
            pub fn get_index(&self, index: usize) -> Option<f64> {
                let mut i = 0usize;
                $( if i == index { return Some(self.$field); } i += 1; )*
                let _ = i;
                None
            }

            fn slot_mut(&mut self, index: usize) -> Option<&mut f64> {
                let mut i = 0usize;
                $( if i == index { return Some(&mut self.$field); } i += 1; )*
                let _ = i;
                None
            }
        }
    };
}

const DEG: f64 = std::f64::consts::PI / 180.0;

parameters! {
    crank_radius: "crankRadius", Real, Fixed, "m", Some("mm"), 0.072, [1e-3, 1.0], "Crank radius r";
    rod_length: "rodLength", Real, Fixed, "m", Some("mm"), 0.223, [1e-3, 5.0], "Connecting rod length, big-end to small-end centre";
    rod_mass: "rodMass", Real, Fixed, "kg", None, 1.7, [1e-3, 1e4], "Connecting rod mass";
    rod_inertia: "rodInertia", Real, Fixed, "kg.m2", None, 0.017, [1e-8, 1e4], "Rod moment of inertia about its centre of mass";
    rod_com_distance: "rodComDistance", Real, Fixed, "m", Some("mm"), 0.072, [0.0, 5.0], "Rod centre of mass distance from the big end";
    piston_mass: "pistonMass", Real, Fixed, "kg", None, 1.39, [1e-3, 1e4], "Piston mass, pin included";
    piston_inertia: "pistonInertia", Real, Fixed, "kg.m2", None, 0.003, [1e-8, 1e3], "Piston moment of inertia about its centre of mass (pin axis direction)";
    piston_radius: "pistonRadius", Real, Fixed, "m", Some("mm"), 0.055, [1e-3, 1.0], "Piston (bore) radius R";
    skirt_length: "skirtLength", Real, Fixed, "m", Some("mm"), 0.0828, [1e-3, 1.0], "Skirt length L_skt";
    skirt_half_angle: "skirtHalfAngle", Real, Fixed, "rad", Some("deg"), 60.0 * DEG, [1.0 * DEG, 89.0 * DEG], "Half angle alpha_s of each skirt arc";
    pin_height: "pinHeight", Real, Fixed, "m", Some("mm"), 0.0373, [-1.0, 1.0], "Pin axis a_p below the skirt top edge";
    com_height: "comHeight", Real, Fixed, "m", Some("mm"), 0.0108, [-1.0, 1.0], "Piston centre of mass b_p below the skirt top edge";
    com_offset: "comOffset", Real, Fixed, "m", Some("mm"), 0.0, [-0.1, 0.1], "Centre of mass C_g lateral from the pin, positive toward major thrust";
    pin_offset: "pinOffset", Real, Fixed, "m", Some("mm"), 0.0, [-0.1, 0.1], "Pin offset C_p from the piston axis, positive toward major thrust";
    clearance: "clearance", Real, Fixed, "m", Some("um"), 50e-6, [1e-7, 1e-3], "Nominal radial clearance c";
    bulge_position: "bulgePosition", Real, Fixed, "1", None, 0.5, [0.0, 1.0], "Barrel bulge y_b as a fraction of the skirt length from the top";
    profile_curvature: "profileCurvature", Real, Fixed, "1/m", None, 0.02, [0.0, 10.0], "Barrel profile curvature kappa: h_skt = kappa (y - y_b)^2 / 2";
    oil_viscosity: "oilViscosity", Real, Tunable, "Pa.s", None, 0.0056, [1e-5, 10.0], "Dynamic oil viscosity mu";
    roughness_piston: "roughnessPiston", Real, Fixed, "m", Some("um"), 0.20e-6, [1e-9, 1e-4], "RMS roughness sigma_1 of the skirt";
    roughness_liner: "roughnessLiner", Real, Fixed, "m", Some("um"), 0.50e-6, [1e-9, 1e-4], "RMS roughness sigma_2 of the liner";
    asperity_density_radius_roughness: "asperityDensityRadiusRoughness", Real, Fixed, "1", None, 0.04, [1e-4, 10.0], "Greenwood-Tripp eta*beta*sigma";
    asperity_slope: "asperitySlope", Real, Fixed, "1", None, 0.001, [1e-6, 1.0], "Greenwood-Tripp sigma/beta";
    composite_modulus: "compositeModulus", Real, Fixed, "Pa", Some("GPa"), 5.06e10, [1e6, 1e13], "Composite elastic modulus E* = [(1-nu1^2)/E1 + (1-nu2^2)/E2]^-1";
    boundary_friction: "boundaryFriction", Real, Fixed, "1", None, 0.1, [0.0, 2.0], "Boundary (asperity) friction coefficient mu_b";
    gravity: "gravity", Real, Fixed, "m/s2", None, 9.81, [0.0, 100.0], "Gravitational acceleration, acting along -y (toward the crank)";
    crank_angle_start: "crankAngleStart", Real, Fixed, "rad", Some("deg"), 0.0, [-1e4, 1e4], "Crank angle at the start time (0 = TDC)";
    baumgarte_alpha: "baumgarteAlpha", Real, Fixed, "1/s", None, 1000.0, [0.0, 1e7], "Baumgarte velocity feedback theta (2 theta dPhi/dt)";
    baumgarte_beta: "baumgarteBeta", Real, Fixed, "1/s", None, 1000.0, [0.0, 1e7], "Baumgarte position feedback zeta (zeta^2 Phi)";
    mesh_circumferential: "meshCircumferential", Integer, Fixed, "1", None, 12.0, [2.0, 400.0], "Finite elements across each skirt arc";
    mesh_axial: "meshAxial", Integer, Fixed, "1", None, 20.0, [2.0, 400.0], "Finite elements along the skirt";
    tolerance: "tolerance", Real, Fixed, "1", None, 1e-5, [1e-10, 1e-1], "Relative tolerance of the time integrator";
    crank_offset: "crankOffset", Real, Fixed, "m", Some("mm"), 0.0, [-0.1, 0.1], "Crankshaft axis offset from the bore axis toward the major thrust side (crank angle 0 = crank pin straight above the crankshaft axis)";
    skirt_top_depth_at_tdc: "skirtTopDepthAtTdc", Real, Fixed, "m", Some("mm"), 0.025, [0.0, 1.0], "Depth of the skirt top edge below the cylinder deck at top dead centre; places the skirt on the bore distortion table, whose z_m runs from the deck toward the crank";
    elastic_skirt: "elasticSkirt", Boolean, Fixed, "1", None, 0.0, [0.0, 1.0], "Elastic skirt: film thickness h = h_rigid + C F with the compliance of skirtComplianceFile (docs/elastic.md)";
    compliance_scale: "complianceScale", Real, Fixed, "1", None, 1.0, [0.0, 1e3], "Multiplier on the skirt compliance matrix (stiffness studies; 0 = rigid)";
    compliance_modes: "complianceModes", Integer, Fixed, "1", None, 120.0, [0.0, 1e5], "Most compliant modes of the skirt compliance matrix kept in the elastic coupling (0 = all; all when the matrix has fewer; docs/elastic.md)";
    elastic_iteration_limit: "elasticIterationLimit", Integer, Fixed, "1", None, 40.0, [1.0, 1000.0], "Largest Newton iterations of one coupled film-deflection solve; a solve that needs more fails the step (fmi2Discard, the state kept at the last good time)";
    cavitation_model: "cavitationModel", Integer, Fixed, "1", None, 0.0, [0.0, 1.0], "Film cavitation model: 0 = Reynolds (p >= 0, mass not conserved, cavitated zones shear as a full film), 1 = mass-conserving JFO (Elrod-Adams p-theta, Ausas et al. 2007; film fraction theta in the state, shear scaled by theta; docs/cavitation.md)";
    oil_supply_thickness: "oilSupplyThickness", Real, Fixed, "m", Some("um"), 0.01, [0.0, 1.0], "Uniform liner oil film meeting the skirt's leading edge (with cavitationModel = 1): the inflow is min(oilSupplyThickness, gap) u/2; the default 10 mm exceeds every gap, i.e. fully flooded";
    held_gap_reuse: "heldGapReuse", Boolean, Fixed, "1", None, 1.0, [0.0, 1.0], "Film reuse across steps: after a film solve whose check passed, the next two or three integrator steps (three where the check leaves room) take that film re-solved for their squeeze rates and piston velocity (same gap and factor; loads carried to their positions by a secant stiffness) instead of new solves, and so do the Newton iterations after a solve; each solve checks the reuse error against a tenth of the tolerance (docs/architecture.md, Held-gap steps). Rigid Reynolds film on a round bore only; 0 = a film solve in every step";
}

impl ParamSpec {
    /// Checks one value against this parameter's type and range.
    pub fn check(&self, value: f64) -> Result<(), ParamError> {
        if !value.is_finite() {
            return Err(ParamError::NotFinite {
                name: self.name,
                value,
                unit: self.unit,
                min: self.min,
                max: self.max,
            });
        }
        if self.kind == ParamKind::Boolean && value != 0.0 && value != 1.0 {
            return Err(ParamError::NotBoolean {
                name: self.name,
                value,
            });
        }
        if self.kind == ParamKind::Integer && value.fract() != 0.0 {
            return Err(ParamError::NotInteger {
                name: self.name,
                value,
                min: self.min,
                max: self.max,
            });
        }
        if value < self.min || value > self.max {
            return Err(ParamError::OutOfRange {
                name: self.name,
                value,
                unit: self.unit,
                min: self.min,
                max: self.max,
            });
        }
        Ok(())
    }
}

/// Index of a parameter in [`PARAMETERS`] by name.
pub fn index_of(name: &str) -> Option<usize> {
    PARAMETERS.iter().position(|p| p.name == name)
}

impl Parameters {
    /// The reference engine of DESIGN.md §6.
    pub fn reference_engine() -> Self {
        Self::default()
    }

    /// Sets a parameter by table index, checking its own range (not cross-checks).
    pub fn set_index(&mut self, index: usize, value: f64) -> Result<(), ParamError> {
        let spec = PARAMETERS
            .get(index)
            .ok_or_else(|| ParamError::Unknown(format!("#{index}")))?;
        spec.check(value)?;
        let slot = self
            .slot_mut(index)
            .ok_or_else(|| ParamError::Unknown(spec.name.to_string()))?;
        *slot = value;
        Ok(())
    }

    /// Sets a parameter by its FMU name (SI value), checking its range.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let index = index_of(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        self.set_index(index, value)
    }

    /// Reads a parameter by its FMU name.
    pub fn get(&self, name: &str) -> Option<f64> {
        index_of(name).and_then(|i| self.get_index(i))
    }

    /// Applies `NAME=VALUE` (SI value), as given to the CLI's `--set`.
    pub fn apply_assignment(&mut self, assignment: &str) -> Result<(), ParamError> {
        let (name, text) = assignment
            .split_once('=')
            .ok_or_else(|| ParamError::Parse {
                name: assignment.to_string(),
                text: String::new(),
            })?;
        let name = name.trim();
        if index_of(name).is_none() {
            return Err(ParamError::Unknown(name.to_string()));
        }
        let value: f64 = text.trim().parse().map_err(|_| ParamError::Parse {
            name: name.to_string(),
            text: text.to_string(),
        })?;
        self.set(name, value)
    }

    /// Checks every value against its range and the cross-parameter conditions.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (i, spec) in PARAMETERS.iter().enumerate() {
            spec.check(self.get_index(i).unwrap_or(f64::NAN))?;
        }
        if self.rod_length <= 1.05 * self.crank_radius {
            return Err(ParamError::Inconsistent(format!(
                "rodLength ({} m) must exceed crankRadius ({} m) by at least 5 %",
                self.rod_length, self.crank_radius
            )));
        }
        if self.rod_com_distance > self.rod_length {
            return Err(ParamError::Inconsistent(format!(
                "rodComDistance ({} m) must not exceed rodLength ({} m)",
                self.rod_com_distance, self.rod_length
            )));
        }
        let lateral = (self.crank_offset - self.pin_offset).abs() + self.crank_radius;
        if lateral > 0.95 * self.rod_length {
            return Err(ParamError::Inconsistent(format!(
                "crankRadius + |crankOffset - pinOffset| ({lateral} m) must stay below 95 % of rodLength ({} m)",
                self.rod_length
            )));
        }
        if self.clearance >= 0.1 * self.piston_radius {
            return Err(ParamError::Inconsistent(format!(
                "clearance ({} m) must be below 10 % of pistonRadius ({} m)",
                self.clearance, self.piston_radius
            )));
        }
        if self.uses_jfo() && self.is_elastic() {
            return Err(ParamError::Inconsistent(
                "cavitationModel = 1 (mass-conserving) is not available with elasticSkirt = 1; use cavitationModel = 0".into(),
            ));
        }
        let nodes = (self.mesh_circumferential + 1.0) * (self.mesh_axial + 1.0);
        if nodes > 40_000.0 {
            return Err(ParamError::Inconsistent(format!(
                "meshCircumferential x meshAxial gives {nodes} nodes per arc; at most 40000 are allowed"
            )));
        }
        Ok(())
    }

    /// Composite RMS roughness sigma = sqrt(sigma_1^2 + sigma_2^2) [m].
    pub fn composite_roughness(&self) -> f64 {
        self.roughness_piston.hypot(self.roughness_liner)
    }

    /// Elements across each arc, as an integer.
    pub fn mesh_circumferential_count(&self) -> usize {
        self.mesh_circumferential as usize
    }

    /// Whether the skirt is elastic (`elasticSkirt`).
    pub fn is_elastic(&self) -> bool {
        self.elastic_skirt != 0.0
    }

    /// Whether the film is the mass-conserving JFO model (`cavitationModel` = 1).
    pub fn uses_jfo(&self) -> bool {
        self.cavitation_model == 1.0
    }

    /// Elements along the skirt, as an integer.
    pub fn mesh_axial_count(&self) -> usize {
        self.mesh_axial as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_engine_is_valid_and_in_table_order() {
        let p = Parameters::reference_engine();
        p.validate().unwrap();
        for (i, spec) in PARAMETERS.iter().enumerate() {
            assert_eq!(p.get_index(i), Some(spec.start), "{}", spec.name);
            assert_eq!(p.get(spec.name), Some(spec.start));
        }
        assert!((p.composite_roughness() - 0.5385e-6).abs() < 1e-9);
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let mut p = Parameters::default();
        let e = p.set("clearance", -1e-6).unwrap_err();
        assert!(e.to_string().contains("clearance"), "{e}");
        let e = p.set("oilViscosity", f64::NAN).unwrap_err();
        assert!(e.to_string().contains("oilViscosity"), "{e}");
        let e = p.set("meshAxial", 10.5).unwrap_err();
        assert!(matches!(e, ParamError::NotInteger { .. }));
        assert!(matches!(
            p.set("nonsense", 1.0),
            Err(ParamError::Unknown(_))
        ));
        p.set("rodLength", 0.05).unwrap();
        assert!(matches!(p.validate(), Err(ParamError::Inconsistent(_))));
    }

    #[test]
    fn assignments_parse() {
        let mut p = Parameters::default();
        p.apply_assignment("clearance=30e-6").unwrap();
        assert_eq!(p.clearance, 30e-6);
        assert!(p.apply_assignment("clearance=abc").is_err());
        assert!(p.apply_assignment("clearance").is_err());
    }
}
