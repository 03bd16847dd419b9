<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <vType id="brisk" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" speedDev="0" speedFactor="1.25"/>
  <flow id="we" type="car" begin="0" end="90" period="6" from="WC" to="CN" departSpeed="max"/>
  <trip id="ego0" type="brisk" depart="0" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego1" type="brisk" depart="6.3" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego2" type="brisk" depart="12.6" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego3" type="brisk" depart="18.9" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego4" type="brisk" depart="25.2" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego5" type="brisk" depart="31.5" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego6" type="brisk" depart="37.8" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego7" type="brisk" depart="44.1" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego8" type="brisk" depart="50.4" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego9" type="brisk" depart="56.7" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego10" type="brisk" depart="63" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego11" type="brisk" depart="69.3" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego12" type="brisk" depart="75.6" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego13" type="brisk" depart="81.9" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego14" type="brisk" depart="88.2" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego15" type="brisk" depart="94.5" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego16" type="brisk" depart="100.8" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego17" type="brisk" depart="107.1" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego18" type="brisk" depart="113.4" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego19" type="brisk" depart="119.7" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego20" type="brisk" depart="126" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego21" type="brisk" depart="132.3" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego22" type="brisk" depart="138.6" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego23" type="brisk" depart="144.9" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego24" type="brisk" depart="151.2" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego25" type="brisk" depart="157.5" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego26" type="brisk" depart="163.8" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego27" type="brisk" depart="170.1" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego28" type="brisk" depart="176.4" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego29" type="brisk" depart="182.7" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego30" type="brisk" depart="189" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego31" type="brisk" depart="195.3" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego32" type="brisk" depart="201.6" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego33" type="brisk" depart="207.9" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego34" type="brisk" depart="214.2" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego35" type="brisk" depart="220.5" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego36" type="brisk" depart="226.8" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego37" type="brisk" depart="233.1" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego38" type="brisk" depart="239.4" from="SC" to="CE" departSpeed="max"/>
  <trip id="ego39" type="brisk" depart="245.7" from="SC" to="CE" departSpeed="max"/>
</routes>
