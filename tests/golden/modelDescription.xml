<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="hand24" guid="{6d6c9d93-c7ad-da84-1a4b-9ec13ccd8b44}" description="Musculoskeletal hand model hand24 (after Blana et al. 2017): 22 DoF (the paper's model has 23: it adds a coupled CMC 4/5 flexion that MyoHand lacks), 24 Hill-type muscles driven by excitations, stepped by a linearised backward-Euler (Rosenbrock) method with exact Jacobians" author="the handsim developers" version="0.1.0" copyright="handsim; model data from myo-sim (Apache-2.0) and the cited sources in the model file" license="Apache-2.0" generationTool="handsim 0.1.0" generationDateAndTime="" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="HandSim" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="fmi2_hand.c" />
      <File name="hs_multibody.c" />
      <File name="hs_muscle.c" />
      <File name="hs_residual.c" />
      <File name="hs_step.c" />
      <File name="hs_ode.c" />
      <File name="hs_solve.c" />
      <File name="hs_params.c" />
      <File name="hs_batch.c" />
      <File name="hs_equilibrium.c" />
      <File name="hs_reflex.c" />
      <File name="hs_srs.c" />
      <File name="hs_explicit.c" />
      <File name="hs_tables.c" />
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="rad">
      <BaseUnit rad="1" />
      <DisplayUnit name="deg" factor="57.29577951308232" />
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1" />
      <DisplayUnit name="deg/s" factor="57.29577951308232" />
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="s">
      <BaseUnit s="1" />
    </Unit>
    <Unit name="m">
      <BaseUnit m="1" />
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1" />
    </Unit>
    <Unit name="1">
      <BaseUnit />
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Time">
      <Real quantity="Time" unit="s" />
    </SimpleType>
    <SimpleType name="Angle">
      <Real quantity="Angle" unit="rad" displayUnit="deg" />
    </SimpleType>
    <SimpleType name="AngularVelocity">
      <Real quantity="AngularVelocity" unit="rad/s" displayUnit="deg/s" />
    </SimpleType>
    <SimpleType name="Force">
      <Real quantity="Force" unit="N" />
    </SimpleType>
    <SimpleType name="Length">
      <Real quantity="Length" unit="m" />
    </SimpleType>
    <SimpleType name="Velocity">
      <Real quantity="Velocity" unit="m/s" />
    </SimpleType>
    <SimpleType name="Activation">
      <Real quantity="Activation" unit="1" />
    </SimpleType>
    <SimpleType name="Excitation">
      <Real quantity="Excitation" unit="1" />
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="life cycle: instantiation, initialization, reset, termination, FMU states" />
    <Category name="logStatusWarning" description="calls that returned fmi2Warning (e.g. an excitation clamped to [0, 1])" />
    <Category name="logStatusDiscard" description="doSteps that returned fmi2Discard (a diverged step, rolled back to the last good point)" />
    <Category name="logStatusError" description="calls that returned fmi2Error; always reported when a logger is given" />
    <Category name="logDebug" description="per-call details (doStep sizes, values set); off unless enabled by fmi2SetDebugLogging" />
    <Category name="logAll" description="all of the above" />
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="4.0" stepSize="0.009" />
  <ModelVariables>
    <ScalarVariable name="solver.h" valueReference="0" description="internal step of the linearised backward-Euler (Rosenbrock) stepper; each doStep takes ceil(H / solver.h) equal steps (1e-05 s &lt;= solver.h &lt;= 0.05 s)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Time" unit="s" min="1e-05" max="0.05" start="0.009" />
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="1" description="gravity acts on the hand" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="solver.subdivide" valueReference="2" description="redo an internal step as two half steps (up to 6 levels) when it would move a joint by more than 0.1 rad; false: the paper's plain fixed step" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="start.equilibrium" valueReference="3" description="true: start at the static equilibrium (zero velocities, muscles and joint moments balanced, activations a0) found by Newton's method from the guess q0: with a0 = 0 the passive equilibrium, unstable as the forearm points up; q0 itself when it already is an equilibrium with a0 (an active equilibrium); where Newton's method from q0 finds none with a0, the activations are raised from the passive equilibrium as t a0, t from 0 to 1 (a homotopy; refused, with the t reached, if it stops short); false: start exactly at q0 (muscles balanced, joint moments not)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="q0.deviation" valueReference="4" description="start angle of deviation, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.274533" max="0.536332" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.flexion" valueReference="5" description="start angle of flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.885398" max="0.885398" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.cmc_flexion" valueReference="6" description="start angle of cmc_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.88" max="0.7999999999999999" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.cmc_abduction" valueReference="7" description="start angle of cmc_abduction, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.6" max="0.88" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.mp_flexion" valueReference="8" description="start angle of mp_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.885398" max="0.798132" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.ip_flexion" valueReference="9" description="start angle of ip_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-1.409" max="0.536332" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp2_flexion" valueReference="10" description="start angle of mcp2_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp2_abduction" valueReference="11" description="start angle of mcp2_abduction, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.361799" max="0.361799" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.pm2_flexion" valueReference="12" description="start angle of pm2_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.md2_flexion" valueReference="13" description="start angle of md2_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.1" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp3_flexion" valueReference="14" description="start angle of mcp3_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp3_abduction" valueReference="15" description="start angle of mcp3_abduction, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.361799" max="0.361799" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.pm3_flexion" valueReference="16" description="start angle of pm3_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.md3_flexion" valueReference="17" description="start angle of md3_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.1" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp4_flexion" valueReference="18" description="start angle of mcp4_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp4_abduction" valueReference="19" description="start angle of mcp4_abduction, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.361799" max="0.361799" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.pm4_flexion" valueReference="20" description="start angle of pm4_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.md4_flexion" valueReference="21" description="start angle of md4_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.1" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp5_flexion" valueReference="22" description="start angle of mcp5_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.mcp5_abduction" valueReference="23" description="start angle of mcp5_abduction, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.361799" max="0.361799" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q0.pm5_flexion" valueReference="24" description="start angle of pm5_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.2" />
    </ScalarVariable>
    <ScalarVariable name="q0.md5_flexion" valueReference="25" description="start angle of md5_flexion, within its range (widened by 0.1 rad, where the range's limit spring acts): the guess from which the start equilibrium is found, or the start angle itself with start.equilibrium = false" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-0.1" max="1.6708" start="0.1" />
    </ScalarVariable>
    <ScalarVariable name="a0.ECRL" valueReference="26" description="start activation of ECRL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.ECRB" valueReference="27" description="start activation of ECRB: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.ECU" valueReference="28" description="start activation of ECU: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FCR" valueReference="29" description="start activation of FCR: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FCU" valueReference="30" description="start activation of FCU: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.PL" valueReference="31" description="start activation of PL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDSL" valueReference="32" description="start activation of FDSL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDSR" valueReference="33" description="start activation of FDSR: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDSM" valueReference="34" description="start activation of FDSM: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDSI" valueReference="35" description="start activation of FDSI: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDPL" valueReference="36" description="start activation of FDPL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDPR" valueReference="37" description="start activation of FDPR: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDPM" valueReference="38" description="start activation of FDPM: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FDPI" valueReference="39" description="start activation of FDPI: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EDCL" valueReference="40" description="start activation of EDCL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EDCR" valueReference="41" description="start activation of EDCR: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EDCM" valueReference="42" description="start activation of EDCM: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EDCI" valueReference="43" description="start activation of EDCI: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EDM" valueReference="44" description="start activation of EDM: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EIP" valueReference="45" description="start activation of EIP: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EPL" valueReference="46" description="start activation of EPL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.EPB" valueReference="47" description="start activation of EPB: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.FPL" valueReference="48" description="start activation of FPL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="a0.APL" valueReference="49" description="start activation of APL: the FMU starts at rest with these activations, every muscle balanced (with the excitations set to the same values and q0 an active equilibrium, exactly there)" causality="parameter" variability="fixed" initial="exact">
      <Real declaredType="Activation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.ECRL" valueReference="50" description="neural excitation of ECRL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.ECRB" valueReference="51" description="neural excitation of ECRB (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.ECU" valueReference="52" description="neural excitation of ECU (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FCR" valueReference="53" description="neural excitation of FCR (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FCU" valueReference="54" description="neural excitation of FCU (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.PL" valueReference="55" description="neural excitation of PL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDSL" valueReference="56" description="neural excitation of FDSL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDSR" valueReference="57" description="neural excitation of FDSR (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDSM" valueReference="58" description="neural excitation of FDSM (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDSI" valueReference="59" description="neural excitation of FDSI (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDPL" valueReference="60" description="neural excitation of FDPL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDPR" valueReference="61" description="neural excitation of FDPR (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDPM" valueReference="62" description="neural excitation of FDPM (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FDPI" valueReference="63" description="neural excitation of FDPI (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EDCL" valueReference="64" description="neural excitation of EDCL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EDCR" valueReference="65" description="neural excitation of EDCR (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EDCM" valueReference="66" description="neural excitation of EDCM (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EDCI" valueReference="67" description="neural excitation of EDCI (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EDM" valueReference="68" description="neural excitation of EDM (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EIP" valueReference="69" description="neural excitation of EIP (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EPL" valueReference="70" description="neural excitation of EPL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.EPB" valueReference="71" description="neural excitation of EPB (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.FPL" valueReference="72" description="neural excitation of FPL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="excitation.APL" valueReference="73" description="neural excitation of APL (0..1; values outside are clamped, with one warning until the value changes)" causality="input" variability="continuous">
      <Real declaredType="Excitation" unit="1" min="0.0" max="1.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.thumb.x" valueReference="74" description="external force on the thumb tip, x component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.thumb.y" valueReference="75" description="external force on the thumb tip, y component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.thumb.z" valueReference="76" description="external force on the thumb tip, z component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.index.x" valueReference="77" description="external force on the index tip, x component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.index.y" valueReference="78" description="external force on the index tip, y component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.index.z" valueReference="79" description="external force on the index tip, z component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.middle.x" valueReference="80" description="external force on the middle tip, x component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.middle.y" valueReference="81" description="external force on the middle tip, y component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.middle.z" valueReference="82" description="external force on the middle tip, z component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.ring.x" valueReference="83" description="external force on the ring tip, x component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.ring.y" valueReference="84" description="external force on the ring tip, y component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.ring.z" valueReference="85" description="external force on the ring tip, z component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.little.x" valueReference="86" description="external force on the little tip, x component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.little.y" valueReference="87" description="external force on the little tip, y component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_force.little.z" valueReference="88" description="external force on the little tip, z component, base (forearm) frame" causality="input" variability="continuous">
      <Real declaredType="Force" unit="N" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="q.deviation" valueReference="89" description="angle of deviation: within its range [-0.174533, 0.436332] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.174533" max="3.436332" />
    </ScalarVariable>
    <ScalarVariable name="q.flexion" valueReference="90" description="angle of flexion: within its range [-0.785398, 0.785398] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.785398" max="3.785398" />
    </ScalarVariable>
    <ScalarVariable name="q.cmc_flexion" valueReference="91" description="angle of cmc_flexion: within its range [-0.78, 0.7] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.7800000000000002" max="3.7" />
    </ScalarVariable>
    <ScalarVariable name="q.cmc_abduction" valueReference="92" description="angle of cmc_abduction: within its range [-0.5, 0.78] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.5" max="3.7800000000000002" />
    </ScalarVariable>
    <ScalarVariable name="q.mp_flexion" valueReference="93" description="angle of mp_flexion: within its range [-0.785398, 0.698132] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.785398" max="3.698132" />
    </ScalarVariable>
    <ScalarVariable name="q.ip_flexion" valueReference="94" description="angle of ip_flexion: within its range [-1.309, 0.436332] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-4.309" max="3.436332" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp2_flexion" valueReference="95" description="angle of mcp2_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp2_abduction" valueReference="96" description="angle of mcp2_abduction: within its range [-0.261799, 0.261799] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.261799" max="3.261799" />
    </ScalarVariable>
    <ScalarVariable name="q.pm2_flexion" valueReference="97" description="angle of pm2_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.md2_flexion" valueReference="98" description="angle of md2_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp3_flexion" valueReference="99" description="angle of mcp3_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp3_abduction" valueReference="100" description="angle of mcp3_abduction: within its range [-0.261799, 0.261799] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.261799" max="3.261799" />
    </ScalarVariable>
    <ScalarVariable name="q.pm3_flexion" valueReference="101" description="angle of pm3_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.md3_flexion" valueReference="102" description="angle of md3_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp4_flexion" valueReference="103" description="angle of mcp4_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp4_abduction" valueReference="104" description="angle of mcp4_abduction: within its range [-0.261799, 0.261799] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.261799" max="3.261799" />
    </ScalarVariable>
    <ScalarVariable name="q.pm4_flexion" valueReference="105" description="angle of pm4_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.md4_flexion" valueReference="106" description="angle of md4_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp5_flexion" valueReference="107" description="angle of mcp5_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.mcp5_abduction" valueReference="108" description="angle of mcp5_abduction: within its range [-0.261799, 0.261799] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.261799" max="3.261799" />
    </ScalarVariable>
    <ScalarVariable name="q.pm5_flexion" valueReference="109" description="angle of pm5_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="q.md5_flexion" valueReference="110" description="angle of md5_flexion: within its range [0, 1.5708] rad but where its limit spring yields to a load; min and max are the range widened by 3 rad, beyond which a step is rejected" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Angle" unit="rad" displayUnit="deg" min="-3.0" max="4.5708" />
    </ScalarVariable>
    <ScalarVariable name="qd.deviation" valueReference="111" description="angular velocity of deviation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.flexion" valueReference="112" description="angular velocity of flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.cmc_flexion" valueReference="113" description="angular velocity of cmc_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.cmc_abduction" valueReference="114" description="angular velocity of cmc_abduction" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mp_flexion" valueReference="115" description="angular velocity of mp_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.ip_flexion" valueReference="116" description="angular velocity of ip_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp2_flexion" valueReference="117" description="angular velocity of mcp2_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp2_abduction" valueReference="118" description="angular velocity of mcp2_abduction" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.pm2_flexion" valueReference="119" description="angular velocity of pm2_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.md2_flexion" valueReference="120" description="angular velocity of md2_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp3_flexion" valueReference="121" description="angular velocity of mcp3_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp3_abduction" valueReference="122" description="angular velocity of mcp3_abduction" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.pm3_flexion" valueReference="123" description="angular velocity of pm3_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.md3_flexion" valueReference="124" description="angular velocity of md3_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp4_flexion" valueReference="125" description="angular velocity of mcp4_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp4_abduction" valueReference="126" description="angular velocity of mcp4_abduction" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.pm4_flexion" valueReference="127" description="angular velocity of pm4_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.md4_flexion" valueReference="128" description="angular velocity of md4_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp5_flexion" valueReference="129" description="angular velocity of mcp5_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.mcp5_abduction" valueReference="130" description="angular velocity of mcp5_abduction" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.pm5_flexion" valueReference="131" description="angular velocity of pm5_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="qd.md5_flexion" valueReference="132" description="angular velocity of md5_flexion" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="AngularVelocity" unit="rad/s" displayUnit="deg/s" min="-10000.0" max="10000.0" />
    </ScalarVariable>
    <ScalarVariable name="activation.ECRL" valueReference="133" description="activation of ECRL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.ECRB" valueReference="134" description="activation of ECRB (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.ECU" valueReference="135" description="activation of ECU (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FCR" valueReference="136" description="activation of FCR (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FCU" valueReference="137" description="activation of FCU (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.PL" valueReference="138" description="activation of PL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDSL" valueReference="139" description="activation of FDSL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDSR" valueReference="140" description="activation of FDSR (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDSM" valueReference="141" description="activation of FDSM (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDSI" valueReference="142" description="activation of FDSI (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDPL" valueReference="143" description="activation of FDPL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDPR" valueReference="144" description="activation of FDPR (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDPM" valueReference="145" description="activation of FDPM (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FDPI" valueReference="146" description="activation of FDPI (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EDCL" valueReference="147" description="activation of EDCL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EDCR" valueReference="148" description="activation of EDCR (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EDCM" valueReference="149" description="activation of EDCM (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EDCI" valueReference="150" description="activation of EDCI (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EDM" valueReference="151" description="activation of EDM (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EIP" valueReference="152" description="activation of EIP (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EPL" valueReference="153" description="activation of EPL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.EPB" valueReference="154" description="activation of EPB (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.FPL" valueReference="155" description="activation of FPL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="activation.APL" valueReference="156" description="activation of APL (eq 3); nominally 0..1, the linearised step can pass a bound briefly after a sudden change of the excitation" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Activation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="force.ECRL" valueReference="157" description="tendon tension of ECRL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.ECRB" valueReference="158" description="tendon tension of ECRB, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.ECU" valueReference="159" description="tendon tension of ECU, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FCR" valueReference="160" description="tendon tension of FCR, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FCU" valueReference="161" description="tendon tension of FCU, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.PL" valueReference="162" description="tendon tension of PL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDSL" valueReference="163" description="tendon tension of FDSL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDSR" valueReference="164" description="tendon tension of FDSR, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDSM" valueReference="165" description="tendon tension of FDSM, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDSI" valueReference="166" description="tendon tension of FDSI, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDPL" valueReference="167" description="tendon tension of FDPL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDPR" valueReference="168" description="tendon tension of FDPR, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDPM" valueReference="169" description="tendon tension of FDPM, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FDPI" valueReference="170" description="tendon tension of FDPI, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EDCL" valueReference="171" description="tendon tension of EDCL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EDCR" valueReference="172" description="tendon tension of EDCR, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EDCM" valueReference="173" description="tendon tension of EDCM, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EDCI" valueReference="174" description="tendon tension of EDCI, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EDM" valueReference="175" description="tendon tension of EDM, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EIP" valueReference="176" description="tendon tension of EIP, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EPL" valueReference="177" description="tendon tension of EPL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.EPB" valueReference="178" description="tendon tension of EPB, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.FPL" valueReference="179" description="tendon tension of FPL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="force.APL" valueReference="180" description="tendon tension of APL, N, always &gt; 0 (a slack tendon's tends to 0 from above: it never pushes): F_max times the series-element force" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Force" unit="N" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.thumb.x" valueReference="181" description="x of the point where fingertip_force.thumb acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.thumb.y" valueReference="182" description="y of the point where fingertip_force.thumb acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.thumb.z" valueReference="183" description="z of the point where fingertip_force.thumb acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.index.x" valueReference="184" description="x of the point where fingertip_force.index acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.index.y" valueReference="185" description="y of the point where fingertip_force.index acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.index.z" valueReference="186" description="z of the point where fingertip_force.index acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.middle.x" valueReference="187" description="x of the point where fingertip_force.middle acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.middle.y" valueReference="188" description="y of the point where fingertip_force.middle acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.middle.z" valueReference="189" description="z of the point where fingertip_force.middle acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.ring.x" valueReference="190" description="x of the point where fingertip_force.ring acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.ring.y" valueReference="191" description="y of the point where fingertip_force.ring acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.ring.z" valueReference="192" description="z of the point where fingertip_force.ring acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.little.x" valueReference="193" description="x of the point where fingertip_force.little acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.little.y" valueReference="194" description="y of the point where fingertip_force.little acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip.little.z" valueReference="195" description="z of the point where fingertip_force.little acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Length" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.thumb.x" valueReference="196" description="x velocity of the point where fingertip_force.thumb acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.thumb.y" valueReference="197" description="y velocity of the point where fingertip_force.thumb acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.thumb.z" valueReference="198" description="z velocity of the point where fingertip_force.thumb acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.index.x" valueReference="199" description="x velocity of the point where fingertip_force.index acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.index.y" valueReference="200" description="y velocity of the point where fingertip_force.index acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.index.z" valueReference="201" description="z velocity of the point where fingertip_force.index acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.middle.x" valueReference="202" description="x velocity of the point where fingertip_force.middle acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.middle.y" valueReference="203" description="y velocity of the point where fingertip_force.middle acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.middle.z" valueReference="204" description="z velocity of the point where fingertip_force.middle acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.ring.x" valueReference="205" description="x velocity of the point where fingertip_force.ring acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.ring.y" valueReference="206" description="y velocity of the point where fingertip_force.ring acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.ring.z" valueReference="207" description="z velocity of the point where fingertip_force.ring acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.little.x" valueReference="208" description="x velocity of the point where fingertip_force.little acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.little.y" valueReference="209" description="y velocity of the point where fingertip_force.little acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_velocity.little.z" valueReference="210" description="z velocity of the point where fingertip_force.little acts (the far end of the distal phalanx), base (forearm) frame: x anterior, y to the subject's left, z up the forearm" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Velocity" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.thumb.w" valueReference="211" description="w of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the thumb's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.thumb.x" valueReference="212" description="x of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the thumb's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.thumb.y" valueReference="213" description="y of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the thumb's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.thumb.z" valueReference="214" description="z of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the thumb's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.index.w" valueReference="215" description="w of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the index's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.index.x" valueReference="216" description="x of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the index's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.index.y" valueReference="217" description="y of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the index's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.index.z" valueReference="218" description="z of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the index's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.middle.w" valueReference="219" description="w of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the middle's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.middle.x" valueReference="220" description="x of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the middle's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.middle.y" valueReference="221" description="y of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the middle's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.middle.z" valueReference="222" description="z of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the middle's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.ring.w" valueReference="223" description="w of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the ring's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.ring.x" valueReference="224" description="x of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the ring's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.ring.y" valueReference="225" description="y of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the ring's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.ring.z" valueReference="226" description="z of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the ring's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.little.w" valueReference="227" description="w of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the little's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.little.x" valueReference="228" description="x of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the little's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.little.y" valueReference="229" description="y of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the little's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="fingertip_orientation.little.z" valueReference="230" description="z of the unit quaternion (w, x, y, z; w &gt;= 0) turning the base frame into the little's distal link frame (its fingertip point is fixed in that frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" />
    </ScalarVariable>
    <ScalarVariable name="strength" valueReference="231" description="factor on every muscle's F_max (times its own strength.&lt;MUSCLE&gt;); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.ECRL" valueReference="232" description="factor on ECRL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.ECRB" valueReference="233" description="factor on ECRB's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.ECU" valueReference="234" description="factor on ECU's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FCR" valueReference="235" description="factor on FCR's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FCU" valueReference="236" description="factor on FCU's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.PL" valueReference="237" description="factor on PL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDSL" valueReference="238" description="factor on FDSL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDSR" valueReference="239" description="factor on FDSR's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDSM" valueReference="240" description="factor on FDSM's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDSI" valueReference="241" description="factor on FDSI's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDPL" valueReference="242" description="factor on FDPL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDPR" valueReference="243" description="factor on FDPR's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDPM" valueReference="244" description="factor on FDPM's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FDPI" valueReference="245" description="factor on FDPI's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EDCL" valueReference="246" description="factor on EDCL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EDCR" valueReference="247" description="factor on EDCR's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EDCM" valueReference="248" description="factor on EDCM's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EDCI" valueReference="249" description="factor on EDCI's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EDM" valueReference="250" description="factor on EDM's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EIP" valueReference="251" description="factor on EIP's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EPL" valueReference="252" description="factor on EPL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.EPB" valueReference="253" description="factor on EPB's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.FPL" valueReference="254" description="factor on FPL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="strength.APL" valueReference="255" description="factor on APL's F_max (times the global strength); 1: the model's F_max" causality="parameter" variability="tunable">
      <Real unit="1" min="0.01" max="10.0" start="1.0" />
    </ScalarVariable>
    <ScalarVariable name="reflex.gain_length" valueReference="256" description="stretch reflex of every muscle: spindle length gain: excitation per optimal fibre length of stretch beyond the reference; all gains 0 (the default): no reflex, the plain model" causality="parameter" variability="tunable">
      <Real unit="1" min="0.0" max="100.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="reflex.gain_velocity" valueReference="257" description="stretch reflex of every muscle: spindle velocity gain: excitation per optimal fibre length per second of lengthening; all gains 0 (the default): no reflex, the plain model" causality="parameter" variability="tunable">
      <Real unit="s" min="0.0" max="10.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="reflex.gain_force" valueReference="258" description="stretch reflex of every muscle: tendon-organ gain: excitation removed per F_max of tension above the reference (&gt; 0 autogenic inhibition, &lt; 0 positive force feedback); all gains 0 (the default): no reflex, the plain model" causality="parameter" variability="tunable">
      <Real unit="1" min="-10.0" max="10.0" start="0.0" />
    </ScalarVariable>
    <ScalarVariable name="reflex.delay" valueReference="259" description="stretch reflex of every muscle: loop delay (mean delay of the lag chain); hand short-latency stretch reflexes ~0.025-0.03 s, shorter values are for analysis only" causality="parameter" variability="tunable">
      <Real declaredType="Time" unit="s" min="0.001" max="0.2" start="0.025" />
    </ScalarVariable>
    <ScalarVariable name="reflex.t_ref" valueReference="260" description="stretch reflex of every muscle: time constant of the filter the length and force references follow (slow: the reflex resists perturbations, not voluntary motion, which the reference follows)" causality="parameter" variability="tunable">
      <Real declaredType="Time" unit="s" min="0.01" max="1000.0" start="0.5" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.ECRL" valueReference="261" description="the excitation ECRL receives: excitation.ECRL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.ECRL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.ECRB" valueReference="262" description="the excitation ECRB receives: excitation.ECRB plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.ECRB itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.ECU" valueReference="263" description="the excitation ECU receives: excitation.ECU plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.ECU itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FCR" valueReference="264" description="the excitation FCR receives: excitation.FCR plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FCR itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FCU" valueReference="265" description="the excitation FCU receives: excitation.FCU plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FCU itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.PL" valueReference="266" description="the excitation PL receives: excitation.PL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.PL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDSL" valueReference="267" description="the excitation FDSL receives: excitation.FDSL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDSL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDSR" valueReference="268" description="the excitation FDSR receives: excitation.FDSR plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDSR itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDSM" valueReference="269" description="the excitation FDSM receives: excitation.FDSM plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDSM itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDSI" valueReference="270" description="the excitation FDSI receives: excitation.FDSI plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDSI itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDPL" valueReference="271" description="the excitation FDPL receives: excitation.FDPL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDPL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDPR" valueReference="272" description="the excitation FDPR receives: excitation.FDPR plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDPR itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDPM" valueReference="273" description="the excitation FDPM receives: excitation.FDPM plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDPM itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FDPI" valueReference="274" description="the excitation FDPI receives: excitation.FDPI plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FDPI itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EDCL" valueReference="275" description="the excitation EDCL receives: excitation.EDCL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EDCL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EDCR" valueReference="276" description="the excitation EDCR receives: excitation.EDCR plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EDCR itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EDCM" valueReference="277" description="the excitation EDCM receives: excitation.EDCM plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EDCM itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EDCI" valueReference="278" description="the excitation EDCI receives: excitation.EDCI plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EDCI itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EDM" valueReference="279" description="the excitation EDM receives: excitation.EDM plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EDM itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EIP" valueReference="280" description="the excitation EIP receives: excitation.EIP plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EIP itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EPL" valueReference="281" description="the excitation EPL receives: excitation.EPL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EPL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.EPB" valueReference="282" description="the excitation EPB receives: excitation.EPB plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.EPB itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.FPL" valueReference="283" description="the excitation FPL receives: excitation.FPL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.FPL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="excitation_effective.APL" valueReference="284" description="the excitation APL receives: excitation.APL plus its stretch reflex's signal arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.APL itself with the reflex off" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Excitation" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="muscle.srs" valueReference="285" description="short-range stiffness of every muscle (De Groote et al. 2017): a force in parallel with the contractile element, muscle.srs_stiffness times the active isometric force times the fibre's stretch from a reference that follows it (muscle.srs_t_ref), yielding beyond muscle.srs_critical_stretch; small-perturbation stiffness, no force at rest; switched on, the references start at the fibres' lengths of that moment; false (the default): the plain model" causality="parameter" variability="tunable">
      <Boolean start="false" />
    </ScalarVariable>
    <ScalarVariable name="muscle.srs_stiffness" valueReference="286" description="short-range stiffness of every muscle (muscle.srs): short-range stiffness per unit active force: F_max per optimal fibre length of stretch, per unit a F1 (De Groote et al. 2017: 280; Cui et al. 2008's whole-muscle value 23.4)" causality="parameter" variability="tunable">
      <Real unit="1" min="0.0" max="1000.0" start="280.0" />
    </ScalarVariable>
    <ScalarVariable name="muscle.srs_critical_stretch" valueReference="287" description="short-range stiffness of every muscle (muscle.srs): stretch (optimal fibre lengths) beyond which the element yields: its force stays at the plateau (De Groote et al. 2017: 5.7e-3)" causality="parameter" variability="tunable">
      <Real unit="1" min="0.0001" max="0.05" start="0.0057" />
    </ScalarVariable>
    <ScalarVariable name="muscle.srs_t_ref" valueReference="288" description="short-range stiffness of every muscle (muscle.srs): time constant of the filter the element's reference length follows the fibre through (ours, approximate: the ~1 s recovery of short-range stiffness)" causality="parameter" variability="tunable">
      <Real declaredType="Time" unit="s" min="0.001" max="1000.0" start="1.0" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="90" dependencies="" />
      <Unknown index="91" dependencies="" />
      <Unknown index="92" dependencies="" />
      <Unknown index="93" dependencies="" />
      <Unknown index="94" dependencies="" />
      <Unknown index="95" dependencies="" />
      <Unknown index="96" dependencies="" />
      <Unknown index="97" dependencies="" />
      <Unknown index="98" dependencies="" />
      <Unknown index="99" dependencies="" />
      <Unknown index="100" dependencies="" />
      <Unknown index="101" dependencies="" />
      <Unknown index="102" dependencies="" />
      <Unknown index="103" dependencies="" />
      <Unknown index="104" dependencies="" />
      <Unknown index="105" dependencies="" />
      <Unknown index="106" dependencies="" />
      <Unknown index="107" dependencies="" />
      <Unknown index="108" dependencies="" />
      <Unknown index="109" dependencies="" />
      <Unknown index="110" dependencies="" />
      <Unknown index="111" dependencies="" />
      <Unknown index="112" dependencies="" />
      <Unknown index="113" dependencies="" />
      <Unknown index="114" dependencies="" />
      <Unknown index="115" dependencies="" />
      <Unknown index="116" dependencies="" />
      <Unknown index="117" dependencies="" />
      <Unknown index="118" dependencies="" />
      <Unknown index="119" dependencies="" />
      <Unknown index="120" dependencies="" />
      <Unknown index="121" dependencies="" />
      <Unknown index="122" dependencies="" />
      <Unknown index="123" dependencies="" />
      <Unknown index="124" dependencies="" />
      <Unknown index="125" dependencies="" />
      <Unknown index="126" dependencies="" />
      <Unknown index="127" dependencies="" />
      <Unknown index="128" dependencies="" />
      <Unknown index="129" dependencies="" />
      <Unknown index="130" dependencies="" />
      <Unknown index="131" dependencies="" />
      <Unknown index="132" dependencies="" />
      <Unknown index="133" dependencies="" />
      <Unknown index="134" dependencies="" />
      <Unknown index="135" dependencies="" />
      <Unknown index="136" dependencies="" />
      <Unknown index="137" dependencies="" />
      <Unknown index="138" dependencies="" />
      <Unknown index="139" dependencies="" />
      <Unknown index="140" dependencies="" />
      <Unknown index="141" dependencies="" />
      <Unknown index="142" dependencies="" />
      <Unknown index="143" dependencies="" />
      <Unknown index="144" dependencies="" />
      <Unknown index="145" dependencies="" />
      <Unknown index="146" dependencies="" />
      <Unknown index="147" dependencies="" />
      <Unknown index="148" dependencies="" />
      <Unknown index="149" dependencies="" />
      <Unknown index="150" dependencies="" />
      <Unknown index="151" dependencies="" />
      <Unknown index="152" dependencies="" />
      <Unknown index="153" dependencies="" />
      <Unknown index="154" dependencies="" />
      <Unknown index="155" dependencies="" />
      <Unknown index="156" dependencies="" />
      <Unknown index="157" dependencies="" />
      <Unknown index="158" dependencies="" />
      <Unknown index="159" dependencies="" />
      <Unknown index="160" dependencies="" />
      <Unknown index="161" dependencies="" />
      <Unknown index="162" dependencies="" />
      <Unknown index="163" dependencies="" />
      <Unknown index="164" dependencies="" />
      <Unknown index="165" dependencies="" />
      <Unknown index="166" dependencies="" />
      <Unknown index="167" dependencies="" />
      <Unknown index="168" dependencies="" />
      <Unknown index="169" dependencies="" />
      <Unknown index="170" dependencies="" />
      <Unknown index="171" dependencies="" />
      <Unknown index="172" dependencies="" />
      <Unknown index="173" dependencies="" />
      <Unknown index="174" dependencies="" />
      <Unknown index="175" dependencies="" />
      <Unknown index="176" dependencies="" />
      <Unknown index="177" dependencies="" />
      <Unknown index="178" dependencies="" />
      <Unknown index="179" dependencies="" />
      <Unknown index="180" dependencies="" />
      <Unknown index="181" dependencies="" />
      <Unknown index="182" dependencies="" />
      <Unknown index="183" dependencies="" />
      <Unknown index="184" dependencies="" />
      <Unknown index="185" dependencies="" />
      <Unknown index="186" dependencies="" />
      <Unknown index="187" dependencies="" />
      <Unknown index="188" dependencies="" />
      <Unknown index="189" dependencies="" />
      <Unknown index="190" dependencies="" />
      <Unknown index="191" dependencies="" />
      <Unknown index="192" dependencies="" />
      <Unknown index="193" dependencies="" />
      <Unknown index="194" dependencies="" />
      <Unknown index="195" dependencies="" />
      <Unknown index="196" dependencies="" />
      <Unknown index="197" dependencies="" />
      <Unknown index="198" dependencies="" />
      <Unknown index="199" dependencies="" />
      <Unknown index="200" dependencies="" />
      <Unknown index="201" dependencies="" />
      <Unknown index="202" dependencies="" />
      <Unknown index="203" dependencies="" />
      <Unknown index="204" dependencies="" />
      <Unknown index="205" dependencies="" />
      <Unknown index="206" dependencies="" />
      <Unknown index="207" dependencies="" />
      <Unknown index="208" dependencies="" />
      <Unknown index="209" dependencies="" />
      <Unknown index="210" dependencies="" />
      <Unknown index="211" dependencies="" />
      <Unknown index="212" dependencies="" />
      <Unknown index="213" dependencies="" />
      <Unknown index="214" dependencies="" />
      <Unknown index="215" dependencies="" />
      <Unknown index="216" dependencies="" />
      <Unknown index="217" dependencies="" />
      <Unknown index="218" dependencies="" />
      <Unknown index="219" dependencies="" />
      <Unknown index="220" dependencies="" />
      <Unknown index="221" dependencies="" />
      <Unknown index="222" dependencies="" />
      <Unknown index="223" dependencies="" />
      <Unknown index="224" dependencies="" />
      <Unknown index="225" dependencies="" />
      <Unknown index="226" dependencies="" />
      <Unknown index="227" dependencies="" />
      <Unknown index="228" dependencies="" />
      <Unknown index="229" dependencies="" />
      <Unknown index="230" dependencies="" />
      <Unknown index="231" dependencies="" />
      <Unknown index="262" dependencies="51" />
      <Unknown index="263" dependencies="52" />
      <Unknown index="264" dependencies="53" />
      <Unknown index="265" dependencies="54" />
      <Unknown index="266" dependencies="55" />
      <Unknown index="267" dependencies="56" />
      <Unknown index="268" dependencies="57" />
      <Unknown index="269" dependencies="58" />
      <Unknown index="270" dependencies="59" />
      <Unknown index="271" dependencies="60" />
      <Unknown index="272" dependencies="61" />
      <Unknown index="273" dependencies="62" />
      <Unknown index="274" dependencies="63" />
      <Unknown index="275" dependencies="64" />
      <Unknown index="276" dependencies="65" />
      <Unknown index="277" dependencies="66" />
      <Unknown index="278" dependencies="67" />
      <Unknown index="279" dependencies="68" />
      <Unknown index="280" dependencies="69" />
      <Unknown index="281" dependencies="70" />
      <Unknown index="282" dependencies="71" />
      <Unknown index="283" dependencies="72" />
      <Unknown index="284" dependencies="73" />
      <Unknown index="285" dependencies="74" />
    </Outputs>
    <InitialUnknowns>
      <Unknown index="90" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="91" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="92" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="93" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="94" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="95" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="96" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="97" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="98" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="99" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="100" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="101" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="102" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="103" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="104" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="105" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="106" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="107" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="108" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="109" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="110" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="111" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="112" dependencies="" />
      <Unknown index="113" dependencies="" />
      <Unknown index="114" dependencies="" />
      <Unknown index="115" dependencies="" />
      <Unknown index="116" dependencies="" />
      <Unknown index="117" dependencies="" />
      <Unknown index="118" dependencies="" />
      <Unknown index="119" dependencies="" />
      <Unknown index="120" dependencies="" />
      <Unknown index="121" dependencies="" />
      <Unknown index="122" dependencies="" />
      <Unknown index="123" dependencies="" />
      <Unknown index="124" dependencies="" />
      <Unknown index="125" dependencies="" />
      <Unknown index="126" dependencies="" />
      <Unknown index="127" dependencies="" />
      <Unknown index="128" dependencies="" />
      <Unknown index="129" dependencies="" />
      <Unknown index="130" dependencies="" />
      <Unknown index="131" dependencies="" />
      <Unknown index="132" dependencies="" />
      <Unknown index="133" dependencies="" />
      <Unknown index="134" dependencies="27" />
      <Unknown index="135" dependencies="28" />
      <Unknown index="136" dependencies="29" />
      <Unknown index="137" dependencies="30" />
      <Unknown index="138" dependencies="31" />
      <Unknown index="139" dependencies="32" />
      <Unknown index="140" dependencies="33" />
      <Unknown index="141" dependencies="34" />
      <Unknown index="142" dependencies="35" />
      <Unknown index="143" dependencies="36" />
      <Unknown index="144" dependencies="37" />
      <Unknown index="145" dependencies="38" />
      <Unknown index="146" dependencies="39" />
      <Unknown index="147" dependencies="40" />
      <Unknown index="148" dependencies="41" />
      <Unknown index="149" dependencies="42" />
      <Unknown index="150" dependencies="43" />
      <Unknown index="151" dependencies="44" />
      <Unknown index="152" dependencies="45" />
      <Unknown index="153" dependencies="46" />
      <Unknown index="154" dependencies="47" />
      <Unknown index="155" dependencies="48" />
      <Unknown index="156" dependencies="49" />
      <Unknown index="157" dependencies="50" />
      <Unknown index="158" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="159" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="160" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="161" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="162" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="163" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="164" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="165" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="166" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="167" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="168" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="169" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="170" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="171" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="172" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="173" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="174" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="175" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="176" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="177" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="178" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="179" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="180" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="181" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="182" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="183" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="184" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="185" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="186" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="187" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="188" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="189" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="190" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="191" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="192" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="193" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="194" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="195" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="196" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="197" dependencies="" />
      <Unknown index="198" dependencies="" />
      <Unknown index="199" dependencies="" />
      <Unknown index="200" dependencies="" />
      <Unknown index="201" dependencies="" />
      <Unknown index="202" dependencies="" />
      <Unknown index="203" dependencies="" />
      <Unknown index="204" dependencies="" />
      <Unknown index="205" dependencies="" />
      <Unknown index="206" dependencies="" />
      <Unknown index="207" dependencies="" />
      <Unknown index="208" dependencies="" />
      <Unknown index="209" dependencies="" />
      <Unknown index="210" dependencies="" />
      <Unknown index="211" dependencies="" />
      <Unknown index="212" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="213" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="214" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="215" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="216" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="217" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="218" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="219" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="220" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="221" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="222" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="223" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="224" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="225" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="226" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="227" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="228" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="229" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="230" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="231" dependencies="2 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 232 233 234 235 236 237 238 239 240 241 242 243 244 245 246 247 248 249 250 251 252 253 254 255 256" />
      <Unknown index="262" dependencies="51" />
      <Unknown index="263" dependencies="52" />
      <Unknown index="264" dependencies="53" />
      <Unknown index="265" dependencies="54" />
      <Unknown index="266" dependencies="55" />
      <Unknown index="267" dependencies="56" />
      <Unknown index="268" dependencies="57" />
      <Unknown index="269" dependencies="58" />
      <Unknown index="270" dependencies="59" />
      <Unknown index="271" dependencies="60" />
      <Unknown index="272" dependencies="61" />
      <Unknown index="273" dependencies="62" />
      <Unknown index="274" dependencies="63" />
      <Unknown index="275" dependencies="64" />
      <Unknown index="276" dependencies="65" />
      <Unknown index="277" dependencies="66" />
      <Unknown index="278" dependencies="67" />
      <Unknown index="279" dependencies="68" />
      <Unknown index="280" dependencies="69" />
      <Unknown index="281" dependencies="70" />
      <Unknown index="282" dependencies="71" />
      <Unknown index="283" dependencies="72" />
      <Unknown index="284" dependencies="73" />
      <Unknown index="285" dependencies="74" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
