<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T06:23:54.624482+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpyhfsdz3r/n.nod.xml"/>
        <edge-files value="/tmp/tmpyhfsdz3r/n.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/wt-rules/networks/scenarios/zipper/net.net.xml"/>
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

    <location netOffset="300.00,20.00" convBoundary="0.00,0.00,600.00,40.00" origBoundary="-300.00,-20.00,300.00,20.00" projParameter="!"/>

    <edge id=":M_0" function="internal">
        <lane id=":M_0_0" index="0" speed="13.90" length="27.10" shape="274.56,16.70 301.61,18.40"/>
    </edge>
    <edge id=":M_1" function="internal">
        <lane id=":M_1_0" index="0" speed="13.90" length="27.10" shape="274.56,20.09 301.61,18.40"/>
    </edge>

    <edge id="AM" from="A" to="M" priority="-1">
        <lane id="AM_0" index="0" speed="13.90" length="275.06" shape="0.11,-1.60 274.56,16.70"/>
    </edge>
    <edge id="BM" from="B" to="M" priority="-1">
        <lane id="BM_0" index="0" speed="13.90" length="275.27" shape="-0.11,38.40 274.56,20.09"/>
    </edge>
    <edge id="ME" from="M" to="E" priority="-1">
        <lane id="ME_0" index="0" speed="13.90" length="298.39" shape="301.61,18.40 600.00,18.40"/>
    </edge>

    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.21,-3.19"/>
    <junction id="B" type="dead_end" x="0.00" y="40.00" incLanes="" intLanes="" shape="0.00,40.00 -0.21,36.81"/>
    <junction id="E" type="dead_end" x="600.00" y="20.00" incLanes="ME_0" intLanes="" shape="600.00,16.80 600.00,20.00"/>
    <junction id="M" type="zipper" x="300.00" y="20.00" incLanes="AM_0 BM_0" intLanes=":M_0_0 :M_1_0" shape="301.61,20.00 301.61,16.80 274.66,15.10 274.45,18.30 274.45,18.50 274.66,21.69">
        <request index="0" response="10" foes="10" cont="0"/>
        <request index="1" response="01" foes="01" cont="0"/>
    </junction>

    <connection from="AM" to="ME" fromLane="0" toLane="0" via=":M_0_0" dir="s" state="Z"/>
    <connection from="BM" to="ME" fromLane="0" toLane="0" via=":M_1_0" dir="s" state="Z"/>

    <connection from=":M_0" to="ME" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_1" to="ME" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
