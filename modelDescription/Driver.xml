<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Driver" guid="{2b1dae74-0e9b-4600-a96a-7bfaa66e6c9c}" description="Driver: WLTC trace and test procedures, speed PID, torque limiter, end conditions" author="evsim" version="0.1.0" generationTool="evsim fmi-export 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Driver" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="km/h" factor="3.6"/>
      <DisplayUnit name="mph" factor="2.2369362920544025"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
      <DisplayUnit name="%" factor="100"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="km" factor="0.001"/>
      <DisplayUnit name="mm" factor="1000"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="h" factor="0.0002777777777777778"/>
      <DisplayUnit name="ms" factor="1000"/>
      <DisplayUnit name="us" factor="1000000"/>
    </Unit>
    <Unit name="N.s">
      <BaseUnit kg="1" m="1" s="-1"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
      <DisplayUnit name="lbf" factor="0.2248089430997105"/>
    </Unit>
    <Unit name="N.s2">
      <BaseUnit kg="1" m="1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Procedure">
      <Enumeration>
        <Item name="wltc" value="1" description="One WLTC (three or four phases, see extra_high), then finished"/>
        <Item name="city" value="2" description="The city cycle (low + medium phases) repeated until the end condition"/>
        <Item name="consecutive" value="3" description="WLTC followed by a city cycle, repeated until the end condition"/>
        <Item name="stp" value="4" description="Shortened test procedure: DS1, CSS_M, DS2, CSS_E (each DS = WLTC + city)"/>
        <Item name="custom" value="5" description="The speed trace of cycle_file, once or repeated"/>
        <Item name="udds" value="6" description="One UDDS (EPA urban schedule, 1369 s), then finished"/>
        <Item name="hwfet" value="7" description="One HWFET (EPA highway schedule, 765 s), then finished"/>
        <Item name="us06" value="8" description="One US06 (EPA supplemental FTP schedule, 600 s), then finished"/>
        <Item name="ftp75" value="9" description="FTP-75: bag 1 (UDDS 0-505 s), bag 2 (505-1369 s), 10 min soak, bag 3 (0-505 s)"/>
        <Item name="mct" value="10" description="SAE J1634 multi-cycle test: UDDS, HWFET, UDDS, CSC_M, UDDS, HWFET, UDDS, CSC_E"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="StopOn">
      <Enumeration>
        <Item name="depletion" value="1" description="The battery&apos;s end-of-discharge flag"/>
        <Item name="break_off" value="2" description="The WLTP break-off criterion"/>
        <Item name="either" value="3" description="Whichever comes first"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="SegmentKind">
      <Enumeration>
        <Item name="wltc" value="1" description="WLTC (three or four phases)"/>
        <Item name="city" value="2" description="WLTC low and medium phases"/>
        <Item name="custom" value="3" description="The custom trace"/>
        <Item name="css_m" value="4" description="Mid-test constant speed: ramp up, hold, ramp down (STP CSS_M, MCT CSC_M)"/>
        <Item name="css_e" value="5" description="End-of-test constant speed to the end condition (STP CSS_E, MCT CSC_E)"/>
        <Item name="udds" value="6" description="UDDS"/>
        <Item name="hwfet" value="7" description="HWFET"/>
        <Item name="us06" value="8" description="US06"/>
        <Item name="ftp_bag1" value="9" description="FTP-75 bag 1: UDDS 0-505 s, cold-start transient"/>
        <Item name="ftp_bag2" value="10" description="FTP-75 bag 2: UDDS 505-1369 s, stabilized"/>
        <Item name="ftp_bag3" value="11" description="FTP-75 bag 3: UDDS 0-505 s, hot-start transient"/>
        <Item name="soak" value="12" description="Standing 10 min (key-off soak)"/>
        <Item name="pause" value="13" description="Standing 15 s (key-on pause)"/>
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
  <DefaultExperiment startTime="0" stopTime="1800" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="v" valueReference="0" description="Vehicle speed" causality="input" variability="continuous">
      <Real unit="m/s" displayUnit="km/h" min="-1000" max="1000" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="soc" valueReference="1" description="Battery state of charge" causality="input" variability="continuous">
      <Real unit="1" displayUnit="%" min="-1" max="2" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="depleted" valueReference="2" description="Battery end-of-discharge flag" causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="v_ref" valueReference="3" description="Reference speed of the procedure" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" displayUnit="km/h"/>
    </ScalarVariable>
    <ScalarVariable name="T_ref" valueReference="4" description="Torque request to every motor drive (after the torque limiter) for the next step: computed at the end of the last step from the speed and SOC that step held" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_brake" valueReference="5" description="Friction brake torque at the wheels (&gt;= 0) for the next step, as T_ref" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_request" valueReference="6" description="Saturated PID output before the torque limiter, as T_ref" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="grade" valueReference="7" description="Road grade of the trace (0 for WLTC)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <ScalarVariable name="segment" valueReference="8" description="Index of the running segment of the procedure" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="finished" valueReference="9" description="The procedure has reached its end condition" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="break_off" valueReference="10" description="The break-off criterion has been met at least once" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="distance" valueReference="11" description="Distance driven (integral of the speed input)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="km"/>
    </ScalarVariable>
    <ScalarVariable name="t_depleted" valueReference="12" description="Time the depleted flag first arrived (-1: never)" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="s_depleted" valueReference="13" description="Distance when the depleted flag first arrived (-1: never)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m" displayUnit="km"/>
    </ScalarVariable>
    <ScalarVariable name="t_break_off" valueReference="14" description="Time the break-off criterion was first met (-1: never)" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="s_break_off" valueReference="15" description="Distance when the break-off criterion was first met (-1: never)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m" displayUnit="km"/>
    </ScalarVariable>
    <ScalarVariable name="t_finished" valueReference="16" description="Time the procedure finished (-1: not yet)" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="s_finished" valueReference="17" description="Distance when the procedure finished (-1: not yet)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m" displayUnit="km"/>
    </ScalarVariable>
    <ScalarVariable name="procedure" valueReference="18" description="Test procedure" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Procedure" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="extra_high" valueReference="19" description="Four-phase WLTC (true) or three phases without extra high (false)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="css_speed" valueReference="20" description="Constant speed of the CSS segments" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" displayUnit="km/h" min="0" start="27.77777777777778"/>
    </ScalarVariable>
    <ScalarVariable name="css_m_duration" valueReference="21" description="Hold time of CSS_M at css_speed (0 = automatic)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="css_energy_fraction" valueReference="22" description="Automatic CSS_M: energy fraction left at the start of CSS_E" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="cycle_file" valueReference="23" description="Custom trace: CSV file (time_s and speed_kmh, speed_mps or speed_mph columns)" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="repeat" valueReference="24" description="Custom trace: repeat until the end condition (true) or run once" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="Kp" valueReference="25" description="Speed PID proportional gain (N m per m/s)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s" min="0" max="1000000" start="200"/>
    </ScalarVariable>
    <ScalarVariable name="Ki" valueReference="26" description="Speed PID integral gain (N m per m)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="0" max="1000000" start="100"/>
    </ScalarVariable>
    <ScalarVariable name="Kd" valueReference="27" description="Speed PID derivative gain (N m per m/s^2)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s2" min="0" max="1000000" start="25"/>
    </ScalarVariable>
    <ScalarVariable name="T_f" valueReference="28" description="Time constant of the derivative filter" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="T_max" valueReference="29" description="Drive torque limit per motor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="400"/>
    </ScalarVariable>
    <ScalarVariable name="T_gen_max" valueReference="30" description="Regeneration torque limit per motor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="400"/>
    </ScalarVariable>
    <ScalarVariable name="soc_regen" valueReference="31" description="Regeneration allowed only below this state of charge" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.96"/>
    </ScalarVariable>
    <ScalarVariable name="brake_gain" valueReference="32" description="Wheel brake torque per N m of negative request (paths x G)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1000" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="break_off.tolerance" valueReference="33" description="Speed tolerance of the break-off criterion" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" displayUnit="km/h" min="0" start="0.5555555555555556"/>
    </ScalarVariable>
    <ScalarVariable name="break_off.duration" valueReference="34" description="Time outside the tolerance that meets the break-off criterion" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="4"/>
    </ScalarVariable>
    <ScalarVariable name="stop_on" valueReference="35" description="End condition of procedures without an end of their own" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="StopOn" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="ramp.accel" valueReference="36" description="Acceleration of the ramp into a CSS" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="0" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="ramp.decel" valueReference="37" description="Deceleration of the ramp out of CSS_M" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="0" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="stop_on_finish" valueReference="38" description="Return fmi2Discard with fmi2Terminated when the procedure finishes" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="solver.max_step" valueReference="39" description="Longest internal step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="a_trace_max" valueReference="40" description="Largest acceleration between the points of the trace the procedure plays (0 before initialization)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="segment_kind" valueReference="41" description="Kind of the running segment (what segment plays: a cycle, a bag, a soak, ...)" causality="output" variability="discrete" initial="calculated">
      <Enumeration declaredType="SegmentKind"/>
    </ScalarVariable>
    <ScalarVariable name="mct.csc_speed" valueReference="42" description="Speed of the MCT&apos;s constant-speed cycles CSC_M and CSC_E (SAE J1634: 65 mph)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" displayUnit="mph" min="0" start="29.0576"/>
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
      <Unknown index="42" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies="1 2 28 29 31 32" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="6" dependencies="1 2 26 28 29 31 32 33" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="7" dependencies="1 26 28 29 31" dependenciesKind="dependent dependent dependent dependent dependent"/>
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
      <Unknown index="41" dependencies="19" dependenciesKind="dependent"/>
      <Unknown index="42" dependencies="19" dependenciesKind="dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
