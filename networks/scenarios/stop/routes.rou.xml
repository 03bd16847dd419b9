<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <trip id="ego0" type="car" depart="0" from="SC" to="CN" departSpeed="max">
    <stop lane="SC_0" endPos="150" duration="15"/>
  </trip>
  <trip id="ego1" type="car" depart="3" from="SC" to="CN" departSpeed="max"/>
</routes>
