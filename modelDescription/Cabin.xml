<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Cabin" guid="{5c0e3f7a-9b21-4d8e-a6f3-2e7d1c9b4a60}" description="Cabin with solar and occupant loads, HVAC (resistive or heat pump, air conditioning) and battery thermal conditioning" author="evsim" version="0.1.0" generationTool="evsim fmi-export 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Cabin" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="km/h" factor="3.6"/>
      <DisplayUnit name="mph" factor="2.2369362920544025"/>
    </Unit>
    <Unit name="K">
      <BaseUnit K="1"/>
      <DisplayUnit name="degC" factor="1" offset="-273.15"/>
    </Unit>
    <Unit name="W">
      <BaseUnit kg="1" m="2" s="-3"/>
      <DisplayUnit name="kW" factor="0.001"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
      <DisplayUnit name="%" factor="100"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
      <DisplayUnit name="kWh" factor="2.7777777777777776e-7"/>
      <DisplayUnit name="Wh" factor="0.0002777777777777778"/>
    </Unit>
    <Unit name="W/m2">
      <BaseUnit kg="1" s="-3"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="km" factor="0.001"/>
      <DisplayUnit name="mm" factor="1000"/>
    </Unit>
    <Unit name="J/K">
      <BaseUnit kg="1" m="2" s="-2" K="-1"/>
      <DisplayUnit name="kJ/K" factor="0.001"/>
    </Unit>
    <Unit name="W/(m2.K)">
      <BaseUnit kg="1" s="-3" K="-1"/>
    </Unit>
    <Unit name="m2">
      <BaseUnit m="2"/>
      <DisplayUnit name="mm2" factor="1000000"/>
    </Unit>
    <Unit name="W/K">
      <BaseUnit kg="1" m="2" s="-3" K="-1"/>
    </Unit>
    <Unit name="W/(K.s)">
      <BaseUnit kg="1" m="2" s="-4" K="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="h" factor="0.0002777777777777778"/>
      <DisplayUnit name="ms" factor="1000"/>
      <DisplayUnit name="us" factor="1000000"/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="HvacMode">
      <Enumeration>
        <Item name="off" value="1" description="No cabin heating or cooling"/>
        <Item name="auto" value="2" description="Heat or cool the cabin to hvac.T_set"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="Heater">
      <Enumeration>
        <Item name="none" value="1" description="No heating"/>
        <Item name="resistive" value="2" description="Electric resistance heater, COP 1"/>
        <Item name="heat_pump" value="3" description="Heat pump (COP a fraction of the ideal), resistive below hvac.heat_pump_T_min"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Model events: depletion, segment changes, stops"/>
    <Category name="logStatusWarning" description="Calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Calls that return fmi2Discard"/>
    <Category name="logStatusError" description="Calls that return fmi2Error: what was wrong"/>
    <Category name="logStatusFatal" description="Calls that return fmi2Fatal"/>
    <Category name="logAll" description="Every FMI call with its arguments"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3600" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="v" valueReference="0" description="Vehicle speed (the shell&apos;s outer heat transfer)" causality="input" variability="continuous">
      <Real unit="m/s" displayUnit="km/h" min="0" max="200" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="T_batt" valueReference="1" description="Pack temperature (for its conditioning)" causality="input" variability="continuous">
      <Real unit="K" displayUnit="degC" min="150" max="400" start="298.15"/>
    </ScalarVariable>
    <ScalarVariable name="Q_battery" valueReference="2" description="Heat from the pack into the cabin (the battery&apos;s Q_cabin)" causality="input" variability="continuous">
      <Real unit="W" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="T_amb" valueReference="3" description="Ambient air temperature (weather.T_amb, for the other FMUs)" causality="output" variability="discrete" initial="calculated">
      <Real unit="K" displayUnit="degC"/>
    </ScalarVariable>
    <ScalarVariable name="T_cabin" valueReference="4" description="Cabin air temperature" causality="output" variability="continuous" initial="calculated">
      <Real unit="K" displayUnit="degC"/>
    </ScalarVariable>
    <ScalarVariable name="P_hvac" valueReference="5" description="Electric power drawn at the bus over the coming step (heating, cooling, pack conditioning)" causality="output" variability="discrete" initial="calculated">
      <Real unit="W" displayUnit="kW"/>
    </ScalarVariable>
    <ScalarVariable name="P_battery_thermal" valueReference="6" description="Heat put into the pack over the coming step (&lt; 0 cools it)" causality="output" variability="discrete" initial="calculated">
      <Real unit="W" displayUnit="kW"/>
    </ScalarVariable>
    <ScalarVariable name="P_cabin_thermal" valueReference="7" description="Heat put into the cabin over the coming step (&lt; 0 cools it)" causality="output" variability="discrete" initial="calculated">
      <Real unit="W" displayUnit="kW"/>
    </ScalarVariable>
    <ScalarVariable name="P_heating" valueReference="8" description="Electric power for cabin heating over the coming step" causality="output" variability="discrete" initial="calculated">
      <Real unit="W" displayUnit="kW"/>
    </ScalarVariable>
    <ScalarVariable name="P_cooling" valueReference="9" description="Electric power for cabin cooling over the coming step" causality="output" variability="discrete" initial="calculated">
      <Real unit="W" displayUnit="kW"/>
    </ScalarVariable>
    <ScalarVariable name="P_conditioning" valueReference="10" description="Electric power for the pack&apos;s heating or cooling over the coming step" causality="output" variability="discrete" initial="calculated">
      <Real unit="W" displayUnit="kW"/>
    </ScalarVariable>
    <ScalarVariable name="COP" valueReference="11" description="Coefficient of performance of the cabin loop over the coming step (0 when idle)" causality="output" variability="discrete" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="E_heating" valueReference="12" description="Electric energy for cabin heating" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_cooling" valueReference="13" description="Electric energy for cabin cooling" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_conditioning" valueReference="14" description="Electric energy for the pack&apos;s heating and cooling" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_heat_hvac" valueReference="15" description="Heat the HVAC put into the cabin (&lt; 0: taken out)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_heat_ambient" valueReference="16" description="Heat from the ambient through the shell into the cabin" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_heat_solar" valueReference="17" description="Solar heat through the glazing" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_heat_occupants" valueReference="18" description="Sensible heat of the occupants" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_heat_battery" valueReference="19" description="Heat from the pack into the cabin" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_heat_stored" valueReference="20" description="Heat stored in the cabin since the start, C (T_cabin - T_soak)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="E_heat_to_battery" valueReference="21" description="Heat the conditioning put into the pack (&lt; 0: taken out)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <ScalarVariable name="weather.T_amb" valueReference="22" description="Ambient air temperature, also the soak temperature of cabin and pack at the start" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" displayUnit="degC" min="200" max="350" start="298.15"/>
    </ScalarVariable>
    <ScalarVariable name="weather.irradiance" valueReference="23" description="Solar irradiance on the glazing" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/m2" min="0" max="1500" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="weather.elevation" valueReference="24" description="Elevation, for the air density (standard atmosphere)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="-500" max="6000" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.C" valueReference="25" description="Heat capacity of the cabin" causality="parameter" variability="fixed" initial="exact">
      <Real unit="J/K" displayUnit="kJ/K" min="0" start="74366.53201351284"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.length" valueReference="26" description="Length of the flat plate the shell is modelled as (along the flow)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="5.70338144631797"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.width" valueReference="27" description="Width of that plate" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1.765"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.h_shell" valueReference="28" description="Heat transfer coefficient of the shell itself (in series with the outer film)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/(m2.K)" min="0" start="15.029023813975158"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.h_stopped" valueReference="29" description="Outer film coefficient while stopped" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/(m2.K)" min="0" start="234.7984978369895"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.v_stopped" valueReference="30" description="Speed at or below which the car counts as stopped" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" displayUnit="km/h" min="0" start="0.89408"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.glazing_area" valueReference="31" description="Glazing area the irradiance falls on" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" min="0" start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.transmissivity" valueReference="32" description="Solar transmittance of the glazing" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.occupants" valueReference="33" description="People in the car" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="9" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="cabin.occupant_heat" valueReference="34" description="Sensible heat of one occupant" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W" min="0" max="500" start="70"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.mode" valueReference="35" description="What the cabin&apos;s HVAC does" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="HvacMode" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.heater" valueReference="36" description="The cabin&apos;s heat source" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Heater" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.T_set" valueReference="37" description="Cabin set point" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" displayUnit="degC" min="250" max="320" start="295.15"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.deadband" valueReference="38" description="Heating starts below T_set - deadband, cooling above T_set + deadband" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" min="0" max="20" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.Kp" valueReference="39" description="Proportional gain" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/K" min="0" start="881.6321317014631"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.Ki" valueReference="40" description="Integral gain" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/(K.s)" min="0" start="3.2"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.Kd" valueReference="41" description="Derivative gain (on the cabin temperature&apos;s rate)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="J/K" min="0" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.P_i_max" valueReference="42" description="Limit of the integral term" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W" displayUnit="kW" min="0" start="15000"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.P_thermal_max" valueReference="43" description="Most heat the HVAC puts into or takes out of the cabin" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W" displayUnit="kW" min="0" start="15000"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.P_electric_max" valueReference="44" description="Most electric power the cabin&apos;s heating or cooling draws" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W" displayUnit="kW" min="0" start="5000"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.cop_fraction" valueReference="45" description="COP of the heat pump and the air conditioner as a share of the ideal (Carnot) COP" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.1672948274768393"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.cop_dT_min" valueReference="46" description="Smallest temperature lift the ideal COP is computed with" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" min="0.1" start="5"/>
    </ScalarVariable>
    <ScalarVariable name="hvac.heat_pump_T_min" valueReference="47" description="Ambient below which the heat pump hands over to resistance heating" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" displayUnit="degC" min="150" max="350" start="263.15"/>
    </ScalarVariable>
    <ScalarVariable name="battery.heater" valueReference="48" description="The pack&apos;s heat source" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Heater" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="battery.cooling" valueReference="49" description="The air conditioner also cools the pack" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="battery.T_set" valueReference="50" description="Centre of the pack&apos;s temperature band" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" displayUnit="degC" min="250" max="330" start="295.15"/>
    </ScalarVariable>
    <ScalarVariable name="battery.deadband" valueReference="51" description="Half width of the band: heated below T_set - deadband, cooled above T_set + deadband" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" min="0" max="50" start="15"/>
    </ScalarVariable>
    <ScalarVariable name="battery.Kp" valueReference="52" description="Proportional gain" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/K" min="0" start="1000"/>
    </ScalarVariable>
    <ScalarVariable name="battery.Ki" valueReference="53" description="Integral gain" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/(K.s)" min="0" start="1.45"/>
    </ScalarVariable>
    <ScalarVariable name="battery.Kd" valueReference="54" description="Derivative gain" causality="parameter" variability="fixed" initial="exact">
      <Real unit="J/K" min="0" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="battery.P_i_max" valueReference="55" description="Limit of the integral term" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W" displayUnit="kW" min="0" start="15000"/>
    </ScalarVariable>
    <ScalarVariable name="battery.P_thermal_max" valueReference="56" description="Most heat the conditioning puts into or takes out of the pack" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W" displayUnit="kW" min="0" start="15000"/>
    </ScalarVariable>
    <ScalarVariable name="battery.P_electric_max" valueReference="57" description="Most electric power the pack&apos;s conditioning draws" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W" displayUnit="kW" min="0" start="5000"/>
    </ScalarVariable>
    <ScalarVariable name="solver.max_step" valueReference="58" description="Longest internal step (the cabin&apos;s update is exact for held loads)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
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
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="23" dependenciesKind="dependent"/>
      <Unknown index="5" dependencies="23" dependenciesKind="dependent"/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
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
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
