<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T12:19:29.655412+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpovubse0h/n.nod.xml"/>
        <edge-files value="/tmp/tmpovubse0h/n.edg.xml"/>
        <connection-files value="/tmp/tmpovubse0h/n.con.xml"/>
    </input>

    <output>
        <output-file value="/work/wt-lc/networks/scenarios/strategic/net.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,750.00,300.00" origBoundary="0.00,0.00,750.00,300.00" projParameter="!"/>

    <edge id=":A_0" function="internal">
        <lane id=":A_0_0" index="0" speed="13.90" length="0.10" shape="400.00,-4.80 400.00,-4.80"/>
        <lane id=":A_0_1" index="1" speed="13.90" length="0.10" shape="400.00,-1.60 400.00,-1.60"/>
    </edge>
    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="13.90" length="0.10" shape="425.00,-4.80 425.00,-4.80"/>
        <lane id=":B_0_1" index="1" speed="13.90" length="0.10" shape="425.00,-1.60 425.00,-1.60"/>
    </edge>
    <edge id=":J_0" function="internal">
        <lane id=":J_0_0" index="0" speed="13.90" length="11.77" shape="446.00,-4.80 449.50,-4.30 451.91,-3.20 454.16,-2.10 457.20,-1.60"/>
    </edge>
    <edge id=":J_1" function="internal">
        <lane id=":J_1_0" index="0" speed="6.51" length="9.03" shape="446.00,-1.60 448.45,-1.25 450.20,-0.20 451.25,1.55 451.60,4.00"/>
    </edge>

    <edge id="AB" from="A" to="B" priority="-1">
        <lane id="AB_0" index="0" speed="13.90" length="25.00" shape="400.00,-4.80 425.00,-4.80"/>
        <lane id="AB_1" index="1" speed="13.90" length="25.00" shape="400.00,-1.60 425.00,-1.60"/>
    </edge>
    <edge id="BJ" from="B" to="J" priority="-1">
        <lane id="BJ_0" index="0" speed="13.90" length="21.00" shape="425.00,-4.80 446.00,-4.80"/>
        <lane id="BJ_1" index="1" speed="13.90" length="21.00" shape="425.00,-1.60 446.00,-1.60"/>
    </edge>
    <edge id="JE" from="J" to="E" priority="-1">
        <lane id="JE_0" index="0" speed="13.90" length="292.80" shape="457.20,-1.60 750.00,-1.60"/>
    </edge>
    <edge id="JN" from="J" to="N" priority="-1">
        <lane id="JN_0" index="0" speed="13.90" length="296.00" shape="451.60,4.00 451.60,300.00"/>
    </edge>
    <edge id="WA" from="W" to="A" priority="-1">
        <lane id="WA_0" index="0" speed="13.90" length="400.00" shape="0.00,-4.80 400.00,-4.80"/>
        <lane id="WA_1" index="1" speed="13.90" length="400.00" shape="0.00,-1.60 400.00,-1.60"/>
    </edge>

    <junction id="A" type="priority" x="400.00" y="0.00" incLanes="WA_0 WA_1" intLanes=":A_0_0 :A_0_1" shape="400.00,0.00 400.00,-6.40 400.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="B" type="priority" x="425.00" y="0.00" incLanes="AB_0 AB_1" intLanes=":B_0_0 :B_0_1" shape="425.00,0.00 425.00,-6.40 425.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="750.00" y="0.00" incLanes="JE_0" intLanes="" shape="750.00,-3.20 750.00,0.00"/>
    <junction id="J" type="priority" x="450.00" y="0.00" incLanes="BJ_0 BJ_1" intLanes=":J_0_0 :J_1_0" shape="450.00,4.00 453.20,4.00 453.64,1.78 454.20,1.00 454.98,0.44 455.98,0.11 457.20,0.00 457.20,-3.20 454.75,-3.44 453.00,-4.03 450.20,-5.57 448.45,-6.16 446.00,-6.40 446.00,0.00 448.22,0.44 449.00,1.00 449.56,1.78 449.89,2.78">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="N" type="dead_end" x="450.00" y="300.00" incLanes="JN_0" intLanes="" shape="453.20,300.00 450.00,300.00"/>
    <junction id="W" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>

    <connection from="AB" to="BJ" fromLane="0" toLane="0" via=":B_0_0" dir="s" state="M"/>
    <connection from="AB" to="BJ" fromLane="1" toLane="1" via=":B_0_1" dir="s" state="M"/>
    <connection from="BJ" to="JE" fromLane="0" toLane="0" via=":J_0_0" dir="s" state="M"/>
    <connection from="BJ" to="JN" fromLane="1" toLane="0" via=":J_1_0" dir="l" state="M"/>
    <connection from="WA" to="AB" fromLane="0" toLane="0" via=":A_0_0" dir="s" state="M"/>
    <connection from="WA" to="AB" fromLane="1" toLane="1" via=":A_0_1" dir="s" state="M"/>

    <connection from=":A_0" to="AB" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A_0" to="AB" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B_0" to="BJ" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_0" to="BJ" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J_0" to="JE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J_1" to="JN" fromLane="0" toLane="0" dir="l" state="M"/>

</net>
