<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <flow id="we" type="car" begin="0" end="90" period="6" from="WC" to="CE" departSpeed="max"/>
  <trip id="ego0" type="car" depart="0" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego1" type="car" depart="7" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego2" type="car" depart="14" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego3" type="car" depart="21" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego4" type="car" depart="28" from="SC" to="CN" departSpeed="max"/>
  <trip id="ego5" type="car" depart="35" from="SC" to="CN" departSpeed="max"/>
</routes>
