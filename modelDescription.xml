<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="PistonLubrication"
  guid="{f35eace1-7a2e-5376-fabf-e6a6e49bc7e5}"
  description="Piston skirt tribodynamics: average Reynolds equation (Patir-Cheng flow factors, Greenwood-Tripp contact) on the skirt coupled to a crank-rod-piston multibody model"
  version="0.1.0"
  generationTool="piston-lubrication 0.1.0 (fmu::model_description_xml)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="PistonLubrication"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="true"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="1/m">
      <BaseUnit m="-1"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2"/>
      <DisplayUnit name="MPa" factor="1e-6"/>
      <DisplayUnit name="GPa" factor="1e-9"/>
    </Unit>
    <Unit name="Pa.s">
      <BaseUnit kg="1" m="-1" s="-1"/>
    </Unit>
    <Unit name="W">
      <BaseUnit kg="1" m="2" s="-3"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000"/>
      <DisplayUnit name="um" factor="1e6"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m3/s">
      <BaseUnit m="3" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Calls of the FMI functions and state changes"/>
    <Category name="logStatusWarning" description="Warnings: values adjusted or ignored"/>
    <Category name="logStatusDiscard" description="Discarded steps: why the integrator could not reach the communication point"/>
    <Category name="logStatusError" description="Errors: refused calls and values (always logged)"/>
    <Category name="logStatusFatal" description="Fatal errors (always logged)"/>
    <Category name="logSolver" description="Integrator diagnostics reported by the model"/>
    <Category name="logAll" description="All of the above"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="0.07142857142857142" stepSize="4.96031746031746e-5" tolerance="1e-5"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="crankSpeed" valueReference="1" description="Crank angular speed; the crank angle increases with it" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="rpm" min="-2000" max="2000" start="175.92918860102841"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="gasForce" valueReference="2" description="Cylinder gas force on the crown, positive pushing the piston toward the crank" causality="input" variability="continuous">
      <Real unit="N" min="-1e8" max="1e8" start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="sideForce" valueReference="10" description="Lateral force of the skirt on the liner (film + asperity), positive toward the major thrust side" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="frictionForce" valueReference="11" description="Axial skirt friction force on the piston, positive toward the cylinder head" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="tilt" valueReference="12" description="Piston tilt about the pin axis, counterclockwise (x toward major thrust, y toward head); tilt = asin((e_b - e_t)/skirtLength)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="eccentricityTop" valueReference="13" description="e_t: skirt-axis displacement at the skirt top edge, positive toward major thrust" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="um"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="eccentricityBottom" valueReference="14" description="e_b: skirt-axis displacement at the skirt bottom edge, positive toward major thrust" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="um"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="crankAngle" valueReference="15" description="Crank angle integrated from crankSpeed, 0 at TDC, unbounded" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="pistonVelocity" valueReference="16" description="Axial piston velocity, positive toward the cylinder head" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="crankTorque" valueReference="17" description="Torque of the mechanism on the crankshaft, positive driving the rotation" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="minFilmThickness" valueReference="18" description="Smallest film thickness on the skirt" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="um"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="maxFilmPressure" valueReference="19" description="Largest film pressure on the skirt" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="contactForce" valueReference="20" description="Asperity-contact part of sideForce" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="frictionPower" valueReference="21" description="Instantaneous friction power loss |frictionForce * pistonVelocity|" causality="output" variability="continuous" initial="calculated">
      <Real unit="W"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="frictionEnergy" valueReference="22" description="Friction work since the start time" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="lateralKineticEnergy" valueReference="23" description="Slap measure: 1/2 m v_x^2 + 1/2 I (dtilt/dt)^2 of the piston" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="pistonPosition" valueReference="24" description="Axial position of the piston pin above the main bearing" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="pistonAcceleration" valueReference="25" description="Axial piston acceleration, positive toward the head" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="rodForce" valueReference="26" description="Force along the connecting rod, positive in compression" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="mainBearingForceX" valueReference="27" description="Force of the crank on the main bearing, x component" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="mainBearingForceY" valueReference="28" description="Force of the crank on the main bearing, y component" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="maxSkirtDeformation" valueReference="29" description="Largest radial deflection of the elastic skirt over its EHD nodes (0 when elasticSkirt is false)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="um"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="oilFilledFraction" valueReference="30" description="Wetted share of the skirt area: the area mean of the film fraction theta (cavitationModel = 1); 1 with cavitationModel = 0, whose Reynolds film treats the whole gap as full" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="oilOutflow" valueReference="31" description="Oil flow leaving the skirt film through all its edges (cavitationModel = 1; 0 with cavitationModel = 0, which does not compute it)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m3/s"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="skirtProfileFile" valueReference="90" description="Measured skirt shape table (CSV: axial_position_m, radial_drop_m [, ovality_m] [, thermal_growth_m]; docs/geometry.md): an absolute path, or a file name in the FMU's resources folder; empty = the barrel of profileCurvature and bulgePosition" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="boreDistortionFile" valueReference="91" description="Bore distortion table (CSV: z_m from the deck toward the crank, then any of a0_m, a1_m, b1_m, ..., a4_m, b4_m: liner radial deviation a0 + sum a_k cos(k alpha) + b_k sin(k alpha), positive widening the gap; docs/geometry.md): an absolute path, or a file name in the FMU's resources folder; empty = a round bore" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="skirtComplianceFile" valueReference="92" description="Compliance matrix of the elastic skirt (Matrix Market, m/N; its EHD nodes in NAME_nodes.csv beside it; docs/elastic.md), used when elasticSkirt is true: an absolute path, or a file name in the FMU's resources folder; empty = the reference engine's matrix (resources/skirt_compliance.mtx)" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="crankRadius" valueReference="100" description="Crank radius r" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="0.001" max="1" start="0.072"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="rodLength" valueReference="101" description="Connecting rod length, big-end to small-end centre" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="0.001" max="5" start="0.223"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="rodMass" valueReference="102" description="Connecting rod mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0.001" max="10000" start="1.7"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="rodInertia" valueReference="103" description="Rod moment of inertia about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="1e-8" max="10000" start="0.017"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="rodComDistance" valueReference="104" description="Rod centre of mass distance from the big end" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="0" max="5" start="0.072"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="pistonMass" valueReference="105" description="Piston mass, pin included" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0.001" max="10000" start="1.39"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="pistonInertia" valueReference="106" description="Piston moment of inertia about its centre of mass (pin axis direction)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="1e-8" max="1000" start="0.003"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="pistonRadius" valueReference="107" description="Piston (bore) radius R" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="0.001" max="1" start="0.055"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="skirtLength" valueReference="108" description="Skirt length L_skt" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="0.001" max="1" start="0.0828"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="skirtHalfAngle" valueReference="109" description="Half angle alpha_s of each skirt arc" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" min="0.017453292519943295" max="1.5533430342749532" start="1.0471975511965976"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="pinHeight" valueReference="110" description="Pin axis a_p below the skirt top edge" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="-1" max="1" start="0.0373"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="comHeight" valueReference="111" description="Piston centre of mass b_p below the skirt top edge" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="-1" max="1" start="0.0108"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="comOffset" valueReference="112" description="Centre of mass C_g lateral from the pin, positive toward major thrust" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="-0.1" max="0.1" start="0"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="pinOffset" valueReference="113" description="Pin offset C_p from the piston axis, positive toward major thrust" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="-0.1" max="0.1" start="0"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="clearance" valueReference="114" description="Nominal radial clearance c" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="um" min="1e-7" max="0.001" start="5e-5"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="bulgePosition" valueReference="115" description="Barrel bulge y_b as a fraction of the skirt length from the top" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.5"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="profileCurvature" valueReference="116" description="Barrel profile curvature kappa: h_skt = kappa (y - y_b)^2 / 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/m" min="0" max="10" start="0.02"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="oilViscosity" valueReference="117" description="Dynamic oil viscosity mu" causality="parameter" variability="tunable" initial="exact">
      <Real unit="Pa.s" min="1e-5" max="10" start="0.0056"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="roughnessPiston" valueReference="118" description="RMS roughness sigma_1 of the skirt" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="um" min="1e-9" max="1e-4" start="2e-7"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="roughnessLiner" valueReference="119" description="RMS roughness sigma_2 of the liner" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="um" min="1e-9" max="1e-4" start="5e-7"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="asperityDensityRadiusRoughness" valueReference="120" description="Greenwood-Tripp eta*beta*sigma" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1e-4" max="10" start="0.04"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="asperitySlope" valueReference="121" description="Greenwood-Tripp sigma/beta" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1e-6" max="1" start="0.001"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="compositeModulus" valueReference="122" description="Composite elastic modulus E* = [(1-nu1^2)/E1 + (1-nu2^2)/E2]^-1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="GPa" min="1e6" max="1e13" start="5.06e10"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="boundaryFriction" valueReference="123" description="Boundary (asperity) friction coefficient mu_b" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="2" start="0.1"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="gravity" valueReference="124" description="Gravitational acceleration, acting along -y (toward the crank)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="0" max="100" start="9.81"/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="crankAngleStart" valueReference="125" description="Crank angle at the start time (0 = TDC)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="baumgarteAlpha" valueReference="126" description="Baumgarte velocity feedback theta (2 theta dPhi/dt)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/s" min="0" max="1e7" start="1000"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="baumgarteBeta" valueReference="127" description="Baumgarte position feedback zeta (zeta^2 Phi)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/s" min="0" max="1e7" start="1000"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="meshCircumferential" valueReference="128" description="Finite elements across each skirt arc" causality="parameter" variability="fixed" initial="exact">
      <Integer min="2" max="400" start="12"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="meshAxial" valueReference="129" description="Finite elements along the skirt" causality="parameter" variability="fixed" initial="exact">
      <Integer min="2" max="400" start="20"/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="tolerance" valueReference="130" description="Relative tolerance of the time integrator" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1e-10" max="0.1" start="1e-5"/>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="crankOffset" valueReference="131" description="Crankshaft axis offset from the bore axis toward the major thrust side (crank angle 0 = crank pin straight above the crankshaft axis)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="-0.1" max="0.1" start="0"/>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="skirtTopDepthAtTdc" valueReference="132" description="Depth of the skirt top edge below the cylinder deck at top dead centre; places the skirt on the bore distortion table, whose z_m runs from the deck toward the crank" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="0" max="1" start="0.025"/>
    </ScalarVariable>
    <!-- index 61 -->
    <ScalarVariable name="elasticSkirt" valueReference="133" description="Elastic skirt: film thickness h = h_rigid + C F with the compliance of skirtComplianceFile (docs/elastic.md)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 62 -->
    <ScalarVariable name="complianceScale" valueReference="134" description="Multiplier on the skirt compliance matrix (stiffness studies; 0 = rigid)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1000" start="1"/>
    </ScalarVariable>
    <!-- index 63 -->
    <ScalarVariable name="complianceModes" valueReference="135" description="Most compliant modes of the skirt compliance matrix kept in the elastic coupling (0 = all; all when the matrix has fewer; docs/elastic.md)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="100000" start="120"/>
    </ScalarVariable>
    <!-- index 64 -->
    <ScalarVariable name="elasticIterationLimit" valueReference="136" description="Largest Newton iterations of one coupled film-deflection solve; a solve that needs more fails the step (fmi2Discard, the state kept at the last good time)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="1000" start="40"/>
    </ScalarVariable>
    <!-- index 65 -->
    <ScalarVariable name="cavitationModel" valueReference="137" description="Film cavitation model: 0 = Reynolds (p &gt;= 0, mass not conserved, cavitated zones shear as a full film), 1 = mass-conserving JFO (Elrod-Adams p-theta, Ausas et al. 2007; film fraction theta in the state, shear scaled by theta; docs/cavitation.md)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="1" start="0"/>
    </ScalarVariable>
    <!-- index 66 -->
    <ScalarVariable name="oilSupplyThickness" valueReference="138" description="Uniform liner oil film meeting the skirt's leading edge (with cavitationModel = 1): the inflow is min(oilSupplyThickness, gap) u/2; the default 10 mm exceeds every gap, i.e. fully flooded" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="um" min="0" max="1" start="0.01"/>
    </ScalarVariable>
    <!-- index 67 -->
    <ScalarVariable name="heldGapReuse" valueReference="139" description="Film reuse across steps: after a film solve whose check passed, the next two or three integrator steps (three where the check leaves room) take that film re-solved for their squeeze rates and piston velocity (same gap and factor; loads carried to their positions by a secant stiffness) instead of new solves, and so do the Newton iterations after a solve; each solve checks the reuse error against a tenth of the tolerance (docs/architecture.md, Held-gap steps). Rigid Reynolds film on a round bore only; 0 = a film solve in every step" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies="2" dependenciesKind="dependent"/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies="2" dependenciesKind="dependent"/>
      <Unknown index="19" dependencies="2" dependenciesKind="dependent"/>
      <Unknown index="20" dependencies="2" dependenciesKind="dependent"/>
      <Unknown index="21" dependencies="2" dependenciesKind="dependent"/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
