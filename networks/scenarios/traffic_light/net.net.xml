<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T06:23:53.350304+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpqnaikwll/n.nod.xml"/>
        <edge-files value="/tmp/tmpqnaikwll/n.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/wt-rules/networks/scenarios/traffic_light/net.net.xml"/>
        <output.street-names value="false"/>
    </output>

    <tls_building>
        <tls.cycle.time value="60"/>
        <tls.yellow.time value="4"/>
        <tls.default-type value="static"/>
    </tls_building>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="300.00,300.00" convBoundary="0.00,0.00,600.00,600.00" origBoundary="-300.00,-300.00,300.00,300.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="6.51" length="9.03" shape="307.20,301.60 304.75,301.95 303.00,303.00 301.95,304.75 301.60,307.20"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="15.00" length="11.20" shape="307.20,301.60 296.00,301.60"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" speed="6.51" length="9.03" shape="301.60,292.80 301.95,295.25 303.00,297.00 304.75,298.05 307.20,298.40"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="13.90" length="14.40" shape="301.60,292.80 301.60,307.20"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="7.33" length="11.73" shape="301.60,292.80 301.25,296.65 300.20,299.40 298.45,301.05 296.00,301.60"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" speed="15.00" length="11.20" shape="296.00,298.40 307.20,298.40"/>
    </edge>
    <edge id=":C_6" function="internal">
        <lane id=":C_6_0" index="0" speed="7.33" length="2.51" shape="296.00,298.40 298.45,298.95"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" speed="7.33" length="9.21" shape="298.45,298.95 300.20,300.60 301.25,303.35 301.60,307.20"/>
    </edge>

    <edge id="CE" from="C" to="E" priority="1">
        <lane id="CE_0" index="0" speed="15.00" length="292.80" shape="307.20,298.40 600.00,298.40"/>
    </edge>
    <edge id="CN" from="C" to="N" priority="1">
        <lane id="CN_0" index="0" speed="13.90" length="292.80" shape="301.60,307.20 301.60,600.00"/>
    </edge>
    <edge id="CW" from="C" to="W" priority="1">
        <lane id="CW_0" index="0" speed="15.00" length="296.00" shape="296.00,301.60 0.00,301.60"/>
    </edge>
    <edge id="EC" from="E" to="C" priority="1">
        <lane id="EC_0" index="0" speed="15.00" length="292.80" shape="600.00,301.60 307.20,301.60"/>
    </edge>
    <edge id="SC" from="S" to="C" priority="1">
        <lane id="SC_0" index="0" speed="13.90" length="292.80" shape="301.60,0.00 301.60,292.80"/>
    </edge>
    <edge id="WC" from="W" to="C" priority="1">
        <lane id="WC_0" index="0" speed="15.00" length="296.00" shape="0.00,298.40 296.00,298.40"/>
    </edge>

    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="26" state="GGrrrGg"/>
        <phase duration="4"  state="yyrrryy"/>
        <phase duration="26" state="rrGGGrr"/>
        <phase duration="4"  state="rryyyrr"/>
    </tlLogic>

    <junction id="C" type="traffic_light" x="300.00" y="300.00" incLanes="EC_0 SC_0 WC_0" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_5_0 :C_7_0" shape="300.00,307.20 303.20,307.20 303.64,304.98 304.20,304.20 304.98,303.64 305.98,303.31 307.20,303.20 307.20,296.80 304.98,296.36 304.20,295.80 303.64,295.02 303.31,294.02 303.20,292.80 300.00,292.80 299.56,295.02 299.00,295.80 298.22,296.36 297.22,296.69 296.00,296.80 296.00,303.20 298.22,303.64 299.00,304.20 299.56,304.98 299.89,305.98">
        <request index="0" response="0000000" foes="1001000" cont="0"/>
        <request index="1" response="0000000" foes="1011000" cont="0"/>
        <request index="2" response="0100000" foes="0100000" cont="0"/>
        <request index="3" response="1100011" foes="1100011" cont="0"/>
        <request index="4" response="1100010" foes="1100010" cont="0"/>
        <request index="5" response="0000000" foes="0011100" cont="0"/>
        <request index="6" response="0000011" foes="0011011" cont="1"/>
    </junction>
    <junction id="E" type="dead_end" x="600.00" y="300.00" incLanes="CE_0" intLanes="" shape="600.00,300.00 600.00,296.80 600.00,300.00"/>
    <junction id="N" type="dead_end" x="300.00" y="600.00" incLanes="CN_0" intLanes="" shape="303.20,600.00 300.00,600.00"/>
    <junction id="S" type="dead_end" x="300.00" y="0.00" incLanes="" intLanes="" shape="300.00,0.00 303.20,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="300.00" incLanes="CW_0" intLanes="" shape="0.00,300.00 0.00,303.20 0.00,300.00"/>

    <junction id=":C_7_0" type="internal" x="298.45" y="298.95" incLanes=":C_6_0 EC_0" intLanes=":C_0_0 :C_1_0 :C_3_0 :C_4_0"/>

    <connection from="EC" to="CN" fromLane="0" toLane="0" via=":C_0_0" tl="C" linkIndex="0" dir="r" state="O"/>
    <connection from="EC" to="CW" fromLane="0" toLane="0" via=":C_1_0" tl="C" linkIndex="1" dir="s" state="O"/>
    <connection from="SC" to="CE" fromLane="0" toLane="0" via=":C_2_0" tl="C" linkIndex="2" dir="r" state="o"/>
    <connection from="SC" to="CN" fromLane="0" toLane="0" via=":C_3_0" tl="C" linkIndex="3" dir="s" state="o"/>
    <connection from="SC" to="CW" fromLane="0" toLane="0" via=":C_4_0" tl="C" linkIndex="4" dir="l" state="o"/>
    <connection from="WC" to="CE" fromLane="0" toLane="0" via=":C_5_0" tl="C" linkIndex="5" dir="s" state="O"/>
    <connection from="WC" to="CN" fromLane="0" toLane="0" via=":C_6_0" tl="C" linkIndex="6" dir="l" state="o"/>

    <connection from=":C_0" to="CN" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_1" to="CW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_2" to="CE" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_3" to="CN" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_4" to="CW" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_5" to="CE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_6" to="CN" fromLane="0" toLane="0" via=":C_7_0" dir="l" state="m"/>
    <connection from=":C_7" to="CN" fromLane="0" toLane="0" dir="l" state="M"/>

</net>
