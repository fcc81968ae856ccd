<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="DrydenWind"
  guid="{9e9afa01-56ce-4f96-b649-91c6392c34bb}"
  description="MIL-F-8785C low-altitude Dryden turbulence, sigma_w = mu*W_n (Saraiva, De Lellis, Trofino 2014, Sec. 5, eq. 12): exact discrete shaping filters driven by a seeded PRNG, output held between samples"
  author="kitecosim developers" version="0.1.0" generationTool="kitecosim"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="DrydenWind" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="false" providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="kc_api.c"/>
      <File name="kc_instance.c"/>
      <File name="kc_log.c"/>
      <File name="kc_state.c"/>
      <File name="kc_step.c"/>
      <File name="kc_values.c"/>
      <File name="dryden_wind.c"/>
      <File name="dryden_wind_adapter.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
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
    <!-- 1 --><ScalarVariable name="wind_nominal" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="nominal wind speed W_n along +x at reference_height (every height for the constant profile); sigma_w = mu*W_n(20 ft)"><Real unit="m/s" min="0" start="10"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="intensity_factor" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="turbulence intensity factor mu, sigma_w = mu*W20, W20 the mean wind at 20 ft (6.096 m) of the profile (MIL-F-8785C: sigma_w = 0.1*W20; W20 = W_n for the constant profile)"><Real unit="1" min="0" start="0.1"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="seed" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="PRNG seed: same seed gives a bit-identical sequence"><Integer start="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="noise_sample_time" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="sample time T_s of the discrete filters, admissible [1e-4, 100] s"><Real unit="s" min="0.0001" max="100" start="0.01"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="airspeed_source" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="speed V advecting the frozen turbulence: 0 = mean wind wind_mean at the kite, 1 = airspeed input"><Integer min="0" max="1" start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="altitude_min" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="floor of the altitude used in the scale lengths and intensities (> 0)"><Real unit="m" min="0" start="10"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 7 --><ScalarVariable name="altitude" valueReference="6" causality="input" variability="continuous" description="kite altitude above ground z_a (>= 0), read at each sample update"><Real unit="m" start="171"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="airspeed" valueReference="7" causality="input" variability="continuous" description="kite airspeed (> 0), used only with airspeed_source = 1, read at each sample update"><Real unit="m/s" start="10"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="wind_x" valueReference="8" causality="output" variability="continuous" initial="calculated" description="wind W_n + W_t, x component (downwind): W_n + u"><Real unit="m/s"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="wind_y" valueReference="9" causality="output" variability="continuous" initial="calculated" description="wind W_n + W_t, y component (lateral): v"><Real unit="m/s"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="wind_z" valueReference="10" causality="output" variability="continuous" initial="calculated" description="wind W_n + W_t, z component (vertical, up): w"><Real unit="m/s"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="turbulence_x" valueReference="11" causality="output" variability="continuous" initial="calculated" description="turbulence u along the mean wind"><Real unit="m/s"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="turbulence_y" valueReference="12" causality="output" variability="continuous" initial="calculated" description="turbulence v, lateral"><Real unit="m/s"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="turbulence_z" valueReference="13" causality="output" variability="continuous" initial="calculated" description="turbulence w, vertical"><Real unit="m/s"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="turbulence_norm" valueReference="14" causality="output" variability="continuous" initial="calculated" description="norm of the turbulence vector |W_t|"><Real unit="m/s"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="sigma_u" valueReference="15" causality="output" variability="continuous" initial="calculated" description="RMS intensity sigma_u = sigma_v (eq. 12b) at the last sample"><Real unit="m/s"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="sigma_w" valueReference="16" causality="output" variability="continuous" initial="calculated" description="RMS intensity sigma_w = mu*W20 (eq. 12a) at the last sample"><Real unit="m/s"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="scale_length_u" valueReference="17" causality="output" variability="continuous" initial="calculated" description="scale length L_u = L_v at the last sample"><Real unit="m"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="scale_length_w" valueReference="18" causality="output" variability="continuous" initial="calculated" description="scale length L_w at the last sample"><Real unit="m"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="initial_state" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="filter states at t = 0: 0 = drawn from the stationary distribution, 1 = at rest (zero, as a filter simulation started from zero; the gusts build up over L/V)"><Integer min="0" max="1" start="0"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="wind_profile" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="mean wind profile W_n(z): 0 = constant (wind_nominal at every height), 1 = logarithmic, wind_nominal*ln(z/z0)/ln(z_ref/z0), 2 = power law, wind_nominal*(z/z_ref)^a"><Integer min="0" max="2" start="0"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="reference_height" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="height z_ref at which the mean wind is wind_nominal (log and power-law profiles)"><Real unit="m" min="0" start="10"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 23 --><ScalarVariable name="roughness_length" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="roughness length z0 of the logarithmic profile (&lt; reference_height and &lt; altitude_min)"><Real unit="m" min="0" start="0.1"/><Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations></ScalarVariable>
    <!-- 24 --><ScalarVariable name="shear_exponent" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="exponent a of the power-law profile (0: flat)"><Real unit="1" min="0" start="0.14285714285714285"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="wind_mean" valueReference="24" causality="output" variability="continuous" initial="calculated" description="mean wind W_n(h) along +x at h = max(altitude, altitude_min), held at the last sample (wind_x = wind_mean + u)"><Real unit="m/s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="25" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="9" dependencies="1 2 3 6 7 20 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="10" dependencies="1 2 3 6 7 20 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="11" dependencies="1 2 3 6 7 20 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="12" dependencies="1 2 3 6 7 20 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="13" dependencies="1 2 3 6 7 20 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="14" dependencies="1 2 3 6 7 20 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="15" dependencies="1 2 3 6 7 20 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="16" dependencies="1 2 6 7 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="17" dependencies="1 2 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="18" dependencies="6 7" dependenciesKind="dependent dependent"/>
      <Unknown index="19" dependencies="6 7" dependenciesKind="dependent dependent"/>
      <Unknown index="25" dependencies="1 6 7 21 22 23 24" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
