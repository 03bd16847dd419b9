<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <flow id="b" type="car" begin="0" end="60" period="3" from="BM" to="ME" departSpeed="max"/>
  <trip id="ego0" type="car" depart="1" from="AM" to="ME" departSpeed="max"/>
  <trip id="ego1" type="car" depart="4" from="AM" to="ME" departSpeed="max"/>
  <trip id="ego2" type="car" depart="7" from="AM" to="ME" departSpeed="max"/>
  <trip id="ego3" type="car" depart="10" from="AM" to="ME" departSpeed="max"/>
</routes>
