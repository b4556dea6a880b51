<?xml version="1.0" encoding="UTF-8"?>
<!-- Template of the FemurMass FMU's model description: examples/cosim_libcosim.py replaces
     @GUID@ (value references: the order of the enum in femur_mass.c). -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="FemurMass"
  guid="@GUID@"
  description="A femur-like mass on the tibia along the joint axis, pressed by gravity and a muscle-like force, the contact force as input (CartilageContact co-simulation example)"
  generationTool="examples/cosim_libcosim.py"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="FemurMass"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="F" valueReference="0" causality="input" variability="continuous" description="contact force pressing the bones apart (from the contact FMU)"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="stiffness" valueReference="1" causality="input" variability="continuous" description="contact stiffness dF/d delta0 at delta0_ref (0: F held over the step)"><Real unit="N/m" start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="delta0_ref" valueReference="2" causality="input" variability="continuous" description="approach at which F and stiffness were evaluated"><Real unit="m" start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="delta0" valueReference="3" causality="output" variability="continuous" description="approach of the bones x (0 at first contact)"><Real unit="m"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="velocity" valueReference="4" causality="output" variability="continuous" description="dx/dt"><Real unit="m/s"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="muscle_force" valueReference="5" causality="output" variability="continuous" description="muscle-like force pressing the femur onto the tibia"><Real unit="N"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="delta0_start" valueReference="6" causality="output" variability="continuous" description="approach at the start of the last step"><Real unit="m"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="mass" valueReference="7" causality="parameter" variability="fixed" description="moving mass"><Real unit="kg" start="10"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="damping" valueReference="8" causality="parameter" variability="fixed" description="damping of the joint's soft tissue"><Real unit="N.s/m" start="10000"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="gravity" valueReference="9" causality="parameter" variability="fixed" description="gravitational acceleration along the approach"><Real unit="m/s2" start="9.81"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="muscle_peak" valueReference="10" causality="parameter" variability="fixed" description="muscle force after the rise"><Real unit="N" start="1500"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="rise_time" valueReference="11" causality="parameter" variability="fixed" description="duration of the C2 rise of the muscle force"><Real unit="s" start="0.5"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="delta0_initial" valueReference="12" causality="parameter" variability="fixed" description="approach at the start time"><Real unit="m" start="0"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="velocity_initial" valueReference="13" causality="parameter" variability="fixed" description="velocity at the start time"><Real unit="m/s" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="13"/>
      <Unknown index="5" dependencies="14"/>
      <Unknown index="6" dependencies="11 12"/>
      <Unknown index="7" dependencies="13"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
