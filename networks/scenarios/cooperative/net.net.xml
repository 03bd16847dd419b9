<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T12:55:25.474192+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmp_qc9l86w/n.nod.xml"/>
        <edge-files value="/tmp/tmp_qc9l86w/n.edg.xml"/>
        <connection-files value="/tmp/tmp_qc9l86w/n.con.xml"/>
    </input>

    <output>
        <output-file value="/work/wt-lc/networks/scenarios/cooperative/net.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,800.00,0.00" origBoundary="0.00,0.00,800.00,0.00" projParameter="!"/>

    <edge id=":M_0" function="internal">
        <lane id=":M_0_0" index="0" speed="13.90" length="8.00" shape="396.00,-4.80 404.00,-4.80"/>
        <lane id=":M_0_1" index="1" speed="13.90" length="8.00" shape="396.00,-1.60 404.00,-1.60"/>
    </edge>

    <edge id="ME" from="M" to="E" priority="-1">
        <lane id="ME_0" index="0" speed="13.90" length="396.00" shape="404.00,-4.80 800.00,-4.80"/>
        <lane id="ME_1" index="1" speed="13.90" length="396.00" shape="404.00,-1.60 800.00,-1.60"/>
    </edge>
    <edge id="WM" from="W" to="M" priority="-1">
        <lane id="WM_0" index="0" speed="13.90" length="396.00" shape="0.00,-8.00 396.00,-8.00"/>
        <lane id="WM_1" index="1" speed="13.90" length="396.00" shape="0.00,-4.80 396.00,-4.80"/>
        <lane id="WM_2" index="2" speed="13.90" length="396.00" shape="0.00,-1.60 396.00,-1.60"/>
    </edge>

    <junction id="E" type="dead_end" x="800.00" y="0.00" incLanes="ME_0 ME_1" intLanes="" shape="800.00,-6.40 800.00,0.00"/>
    <junction id="M" type="priority" x="400.00" y="0.00" incLanes="WM_0 WM_1 WM_2" intLanes=":M_0_0 :M_0_1" shape="404.00,0.00 404.00,-6.40 400.97,-7.23 399.03,-8.77 397.79,-9.36 396.00,-9.60 396.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="W" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-9.60"/>

    <connection from="WM" to="ME" fromLane="1" toLane="0" via=":M_0_0" dir="s" state="M"/>
    <connection from="WM" to="ME" fromLane="2" toLane="1" via=":M_0_1" dir="s" state="M"/>

    <connection from=":M_0" to="ME" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_0" to="ME" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
