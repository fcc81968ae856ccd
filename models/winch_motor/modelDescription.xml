<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="WinchMotor"
  guid="{d616afe1-9375-4514-b9a5-20e2682d66a3}"
  description="Drum and electric machine of a pumping kite ground station: J*domega/dt = T*r_d - k_m*u_e, reel-out positive (Saraiva, De Lellis, Trofino 2014, Sec. 2)"
  author="kitecosim developers" version="0.1.0" generationTool="kitecosim"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="WinchMotor" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="true" maxOutputDerivativeOrder="0" providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="kc_api.c"/>
      <File name="kc_instance.c"/>
      <File name="kc_log.c"/>
      <File name="kc_state.c"/>
      <File name="kc_step.c"/>
      <File name="kc_values.c"/>
      <File name="winch_motor.c"/>
      <File name="winch_motor_adapter.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N.m/V"><BaseUnit s="1" A="1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
    <Category name="logStatusWarning"/>
    <Category name="logEvents"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="20" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="drum_radius" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="drum radius r_d"><Real unit="m" min="0" max="100" start="0.3"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 2 --><ScalarVariable name="inertia" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="moment of inertia J of drum and machine"><Real unit="kg.m2" min="0" max="1e6" start="2.25"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 3 --><ScalarVariable name="torque_constant" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="torque constant k_m (tau_e = -k_m*u_e)"><Real unit="N.m/V" min="0" max="1e6" start="2"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 4 --><ScalarVariable name="efficiency" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="conversion efficiency eta between electric and mechanical power"><Real unit="1" min="0" max="1" start="0.8"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 5 --><ScalarVariable name="length_start" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="tether length at the start"><Real unit="m" min="0" max="1e6" start="500"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 6 --><ScalarVariable name="speed_start" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="reel speed at the start, reel-out positive"><Real unit="m/s" min="-1000" max="1000" start="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="solver_step" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="internal fixed RK4 step"><Real unit="s" min="1e-06" max="10" start="0.001"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="tension" valueReference="7" causality="input" variability="continuous" description="tether tension T at the drum"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="u_e" valueReference="8" causality="input" variability="continuous" description="motor voltage u_e (positive reels in)"><Real unit="V" start="0"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="tether_length" valueReference="9" causality="output" variability="continuous" initial="calculated" description="tether length r"><Real unit="m"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="reel_speed" valueReference="10" causality="output" variability="continuous" initial="calculated" description="reel speed dr/dt = r_d*omega, reel-out positive"><Real unit="m/s"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="reel_acceleration" valueReference="11" causality="output" variability="continuous" initial="calculated" description="reel acceleration r_d*domega/dt"><Real unit="m/s2"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="omega" valueReference="12" causality="output" variability="continuous" initial="calculated" description="drum angular speed"><Real unit="rad/s"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="motor_torque" valueReference="13" causality="output" variability="continuous" initial="calculated" description="electric torque on the drum tau_e = -k_m*u_e, reel-out positive"><Real unit="N.m"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="power_mechanical" valueReference="14" causality="output" variability="continuous" initial="calculated" description="tether power T*dr/dt (positive while reeling out)"><Real unit="W"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="power_electric" valueReference="15" causality="output" variability="continuous" initial="calculated" description="electric power to the grid (positive generating, negative drawn), efficiency applied in the direction of the power flow"><Real unit="W"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies="8 9" dependenciesKind="dependent dependent"/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies="9" dependenciesKind="dependent"/>
      <Unknown index="15" dependencies="8" dependenciesKind="dependent"/>
      <Unknown index="16" dependencies="9" dependenciesKind="dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="10" dependencies="5" dependenciesKind="dependent"/>
      <Unknown index="11" dependencies="1 6" dependenciesKind="dependent dependent"/>
      <Unknown index="12" dependencies="1 2 3 8 9" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="13" dependencies="1 6" dependenciesKind="dependent dependent"/>
      <Unknown index="14" dependencies="3 9" dependenciesKind="dependent dependent"/>
      <Unknown index="15" dependencies="1 6 8" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="16" dependencies="1 3 4 6 9" dependenciesKind="dependent dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
