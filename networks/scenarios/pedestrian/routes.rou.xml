<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <personFlow id="p" begin="0" end="60" period="7" departPos="3">
    <walk from="CW" to="CN" arrivalPos="30"/>
  </personFlow>
  <trip id="ego0" type="car" depart="5" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego1" type="car" depart="11" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego2" type="car" depart="17" from="SC" to="CN" departSpeed="max"/>
</routes>
