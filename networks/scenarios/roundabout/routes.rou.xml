<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <flow id="circ" type="car" begin="0" end="60" period="8" from="Win" to="Nout" departSpeed="max"/>
  <trip id="ego0" type="car" depart="5" from="Sin" to="Nout" departSpeed="max"/>
  <trip id="ego1" type="car" depart="11" from="Sin" to="Nout" departSpeed="max"/>
  <trip id="ego2" type="car" depart="17" from="Sin" to="Nout" departSpeed="max"/>
</routes>
