//! The FMU's variable table: every input, output and parameter with its value reference,
//! causality, unit and start value. Defined once; the FMI getters and setters, the
//! modelDescription.xml check and the docs all read it.

use crate::params::{ParamKind, Tunability, PARAMETERS};

/// FMI causality of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer, read by the model.
    Input,
    /// Computed by the model.
    Output,
    /// Set before initialization (or tunable).
    Parameter,
}

/// FMI variability of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Changes over time.
    Continuous,
    /// Fixed after initialization.
    Fixed,
    /// May change between communication points.
    Tunable,
}

/// FMI base type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2String (start value always the empty string).
    String,
    /// fmi2Boolean (start 0 = false, 1 = true).
    Boolean,
}

/// What a value reference refers to inside the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// One of the two inputs.
    Input(InputId),
    /// One of the outputs.
    Output(OutputId),
    /// Index into [`PARAMETERS`].
    Parameter(usize),
    /// One of the String parameters.
    StringParameter(StringParamId),
}

/// The String parameters (fixed, set before fmi2ExitInitializationMode).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StringParamId {
    /// skirtProfileFile: the measured skirt shape table (empty: the barrel parameters).
    SkirtProfileFile,
    /// boreDistortionFile: the liner's distortion table (empty: a round bore).
    BoreDistortionFile,
    /// skirtComplianceFile: the elastic skirt's compliance matrix (empty: the reference
    /// matrix).
    SkirtComplianceFile,
}

/// The inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputId {
    /// crankSpeed [rad/s].
    CrankSpeed,
    /// gasForce [N].
    GasForce,
}

/// The outputs, in table order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputId {
    SideForce,
    FrictionForce,
    Tilt,
    EccentricityTop,
    EccentricityBottom,
    CrankAngle,
    PistonVelocity,
    CrankTorque,
    MinFilmThickness,
    MaxFilmPressure,
    ContactForce,
    FrictionPower,
    FrictionEnergy,
    LateralKineticEnergy,
    PistonPosition,
    PistonAcceleration,
    RodForce,
    MainBearingForceX,
    MainBearingForceY,
    MaxSkirtDeformation,
    OilFilledFraction,
    OilOutflow,
}

impl OutputId {
    /// The inputs this output depends on directly at the same instant (FMI direct
    /// feedthrough, ModelStructure/Outputs `dependencies`).
    ///
    /// The mechanism's algebraic outputs (reactions, crank torque, piston acceleration)
    /// come from the augmented system with the gas force applied now, so they follow
    /// `gasForce` at once. Everything else is a function of the state (positions,
    /// velocities, the film at that state): no feedthrough. `crankSpeed` enters the
    /// state at the start of the next step (it moves only the dependent velocities
    /// there), so nothing feeds through from it; see docs/fmi.md.
    pub fn feeds_through(self) -> &'static [InputId] {
        match self {
            OutputId::CrankTorque
            | OutputId::RodForce
            | OutputId::MainBearingForceX
            | OutputId::MainBearingForceY
            | OutputId::PistonAcceleration => &[InputId::GasForce],
            _ => &[],
        }
    }
}

/// One row of the variable table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Name, the contract with users' system models.
    pub name: &'static str,
    /// FMI value reference.
    pub value_reference: u32,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Base type.
    pub var_type: VarType,
    /// SI unit.
    pub unit: &'static str,
    /// Display unit, if any.
    pub display_unit: Option<&'static str>,
    /// Start value (inputs and parameters); outputs have none.
    pub start: Option<f64>,
    /// Meaning, signs included.
    pub description: &'static str,
    /// Where the value lives.
    pub slot: Slot,
}

const fn input(
    name: &'static str,
    vr: u32,
    unit: &'static str,
    display_unit: Option<&'static str>,
    start: f64,
    description: &'static str,
    id: InputId,
) -> Variable {
    Variable {
        name,
        value_reference: vr,
        causality: Causality::Input,
        variability: Variability::Continuous,
        var_type: VarType::Real,
        unit,
        display_unit,
        start: Some(start),
        description,
        slot: Slot::Input(id),
    }
}

const fn output(
    name: &'static str,
    vr: u32,
    unit: &'static str,
    display_unit: Option<&'static str>,
    description: &'static str,
    id: OutputId,
) -> Variable {
    Variable {
        name,
        value_reference: vr,
        causality: Causality::Output,
        variability: Variability::Continuous,
        var_type: VarType::Real,
        unit,
        display_unit,
        start: None,
        description,
        slot: Slot::Output(id),
    }
}

/// Reference-engine crank speed, 1680 rpm [rad/s].
pub const REFERENCE_CRANK_SPEED: f64 = 1680.0 * std::f64::consts::PI / 30.0;

/// Value reference of the first parameter; parameter i has `PARAMETER_VR_BASE + i`.
pub const PARAMETER_VR_BASE: u32 = 100;

/// Inputs and outputs (value references 1..89). String parameters have 90..99, the
/// numeric parameters follow from [`PARAMETERS`].
pub const SIGNALS: &[Variable] = &[
    input("crankSpeed", 1, "rad/s", Some("rpm"), REFERENCE_CRANK_SPEED,
        "Crank angular speed; the crank angle increases with it", InputId::CrankSpeed),
    input("gasForce", 2, "N", None, 0.0,
        "Cylinder gas force on the crown, positive pushing the piston toward the crank", InputId::GasForce),
    output("sideForce", 10, "N", None,
        "Lateral force of the skirt on the liner (film + asperity), positive toward the major thrust side", OutputId::SideForce),
    output("frictionForce", 11, "N", None,
        "Axial skirt friction force on the piston, positive toward the cylinder head", OutputId::FrictionForce),
    output("tilt", 12, "rad", Some("deg"),
        "Piston tilt about the pin axis, counterclockwise (x toward major thrust, y toward head); tilt = asin((e_b - e_t)/skirtLength)", OutputId::Tilt),
    output("eccentricityTop", 13, "m", Some("um"),
        "e_t: skirt-axis displacement at the skirt top edge, positive toward major thrust", OutputId::EccentricityTop),
    output("eccentricityBottom", 14, "m", Some("um"),
        "e_b: skirt-axis displacement at the skirt bottom edge, positive toward major thrust", OutputId::EccentricityBottom),
    output("crankAngle", 15, "rad", Some("deg"),
        "Crank angle integrated from crankSpeed, 0 at TDC, unbounded", OutputId::CrankAngle),
    output("pistonVelocity", 16, "m/s", None,
        "Axial piston velocity, positive toward the cylinder head", OutputId::PistonVelocity),
    output("crankTorque", 17, "N.m", None,
        "Torque of the mechanism on the crankshaft, positive driving the rotation", OutputId::CrankTorque),
    output("minFilmThickness", 18, "m", Some("um"),
        "Smallest film thickness on the skirt", OutputId::MinFilmThickness),
    output("maxFilmPressure", 19, "Pa", Some("MPa"),
        "Largest film pressure on the skirt", OutputId::MaxFilmPressure),
    output("contactForce", 20, "N", None,
        "Asperity-contact part of sideForce", OutputId::ContactForce),
    output("frictionPower", 21, "W", None,
        "Instantaneous friction power loss |frictionForce * pistonVelocity|", OutputId::FrictionPower),
    output("frictionEnergy", 22, "J", None,
        "Friction work since the start time", OutputId::FrictionEnergy),
    output("lateralKineticEnergy", 23, "J", None,
        "Slap measure: 1/2 m v_x^2 + 1/2 I (dtilt/dt)^2 of the piston", OutputId::LateralKineticEnergy),
    output("pistonPosition", 24, "m", Some("mm"),
        "Axial position of the piston pin above the main bearing", OutputId::PistonPosition),
    output("pistonAcceleration", 25, "m/s2", None,
        "Axial piston acceleration, positive toward the head", OutputId::PistonAcceleration),
    output("rodForce", 26, "N", None,
        "Force along the connecting rod, positive in compression", OutputId::RodForce),
    output("mainBearingForceX", 27, "N", None,
        "Force of the crank on the main bearing, x component", OutputId::MainBearingForceX),
    output("mainBearingForceY", 28, "N", None,
        "Force of the crank on the main bearing, y component", OutputId::MainBearingForceY),
    output("maxSkirtDeformation", 29, "m", Some("um"),
        "Largest radial deflection of the elastic skirt over its EHD nodes (0 when elasticSkirt is false)", OutputId::MaxSkirtDeformation),
    output("oilFilledFraction", 30, "1", None,
        "Wetted share of the skirt area: the area mean of the film fraction theta (cavitationModel = 1); 1 with cavitationModel = 0, whose Reynolds film treats the whole gap as full", OutputId::OilFilledFraction),
    output("oilOutflow", 31, "m3/s", None,
        "Oil flow leaving the skirt film through all its edges (cavitationModel = 1; 0 with cavitationModel = 0, which does not compute it)", OutputId::OilOutflow),
];

/// Value reference of the first String parameter (between the outputs and
/// [`PARAMETER_VR_BASE`]).
pub const STRING_PARAMETER_VR_BASE: u32 = 90;

/// The String parameters. An empty value means "not given".
pub const STRING_PARAMETERS: &[Variable] = &[
Variable {
    name: "skirtProfileFile",
    value_reference: STRING_PARAMETER_VR_BASE,
    causality: Causality::Parameter,
    variability: Variability::Fixed,
    var_type: VarType::String,
    unit: "",
    display_unit: None,
    start: None,
    description: "Measured skirt shape table (CSV: axial_position_m, radial_drop_m [, ovality_m] [, thermal_growth_m]; docs/geometry.md): an absolute path, or a file name in the FMU's resources folder; empty = the barrel of profileCurvature and bulgePosition",
    slot: Slot::StringParameter(StringParamId::SkirtProfileFile),
}, Variable {
    name: "boreDistortionFile",
    value_reference: STRING_PARAMETER_VR_BASE + 1,
    causality: Causality::Parameter,
    variability: Variability::Fixed,
    var_type: VarType::String,
    unit: "",
    display_unit: None,
    start: None,
    description: "Bore distortion table (CSV: z_m from the deck toward the crank, then any of a0_m, a1_m, b1_m, ..., a4_m, b4_m: liner radial deviation a0 + sum a_k cos(k alpha) + b_k sin(k alpha), positive widening the gap; docs/geometry.md): an absolute path, or a file name in the FMU's resources folder; empty = a round bore",
    slot: Slot::StringParameter(StringParamId::BoreDistortionFile),
}, Variable {
    name: "skirtComplianceFile",
    value_reference: STRING_PARAMETER_VR_BASE + 2,
    causality: Causality::Parameter,
    variability: Variability::Fixed,
    var_type: VarType::String,
    unit: "",
    display_unit: None,
    start: None,
    description: "Compliance matrix of the elastic skirt (Matrix Market, m/N; its EHD nodes in NAME_nodes.csv beside it; docs/elastic.md), used when elasticSkirt is true: an absolute path, or a file name in the FMU's resources folder; empty = the reference engine's matrix (resources/skirt_compliance.mtx)",
    slot: Slot::StringParameter(StringParamId::SkirtComplianceFile),
}];

/// The outputs' (name, value reference, id), in table order.
pub fn outputs() -> impl Iterator<Item = (&'static str, u32, OutputId)> {
    SIGNALS.iter().filter_map(|v| match v.slot {
        Slot::Output(id) => Some((v.name, v.value_reference, id)),
        _ => None,
    })
}

/// The variable of parameter `index` in [`PARAMETERS`] (value reference
/// `PARAMETER_VR_BASE + index`).
pub fn parameter_variable(index: usize) -> Option<Variable> {
    let p = PARAMETERS.get(index)?;
    Some(Variable {
        name: p.name,
        value_reference: PARAMETER_VR_BASE + index as u32,
        causality: Causality::Parameter,
        variability: match p.tunability {
            Tunability::Fixed => Variability::Fixed,
            Tunability::Tunable => Variability::Tunable,
        },
        var_type: match p.kind {
            ParamKind::Real => VarType::Real,
            ParamKind::Integer => VarType::Integer,
            ParamKind::Boolean => VarType::Boolean,
        },
        unit: p.unit,
        display_unit: p.display_unit,
        start: Some(p.start),
        description: p.description,
        slot: Slot::Parameter(index),
    })
}

/// Every variable of the FMU, in value-reference order.
pub fn all_variables() -> Vec<Variable> {
    let mut vars: Vec<Variable> = SIGNALS.to_vec();
    vars.extend_from_slice(STRING_PARAMETERS);
    vars.extend((0..PARAMETERS.len()).filter_map(parameter_variable));
    vars
}

/// The variable with this value reference (no allocation).
pub fn lookup(value_reference: u32) -> Option<Variable> {
    if value_reference >= PARAMETER_VR_BASE {
        return parameter_variable((value_reference - PARAMETER_VR_BASE) as usize);
    }
    SIGNALS
        .iter()
        .chain(STRING_PARAMETERS)
        .find(|v| v.value_reference == value_reference)
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_and_names_are_unique() {
        let vars = all_variables();
        for (i, a) in vars.iter().enumerate() {
            for b in &vars[i + 1..] {
                assert_ne!(
                    a.value_reference, b.value_reference,
                    "{} {}",
                    a.name, b.name
                );
                assert_ne!(a.name, b.name);
            }
            assert_eq!(lookup(a.value_reference), Some(*a));
        }
        assert_eq!(lookup(99), None);
        assert_eq!(lookup(PARAMETER_VR_BASE + PARAMETERS.len() as u32), None);
    }
}
