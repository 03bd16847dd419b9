<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <flow id="m" type="car" begin="0" end="60" period="2" from="WM" to="ME" departLane="0" departSpeed="max"/>
  <trip id="ego0" type="car" depart="5" from="WM" to="ME" departLane="1" departSpeed="max"/>
</routes>
