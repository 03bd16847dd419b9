<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <flow id="ew" type="car" begin="0" end="60" period="5" from="EC" to="CW" departSpeed="max"/>
  <trip id="ego0" type="car" depart="9" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego1" type="car" depart="15" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego2" type="car" depart="21" from="SC" to="CN" departSpeed="max"/>
</routes>
