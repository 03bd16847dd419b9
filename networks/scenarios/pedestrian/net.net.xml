<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T10:21:37.924016+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmplxnv4uls/n.nod.xml"/>
        <edge-files value="/tmp/tmplxnv4uls/n.edg.xml"/>
        <connection-files value="/tmp/tmplxnv4uls/n.con.xml"/>
    </input>

    <output>
        <output-file value="/work/wt-rules/networks/scenarios/pedestrian/net.net.xml"/>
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

    <pedestrian>
        <walkingareas value="true"/>
    </pedestrian>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" walkingareas="true" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="300.00,300.00" convBoundary="0.00,0.00,300.00,600.00" origBoundary="-300.00,-300.00,300.00,300.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" disallow="pedestrian" speed="13.90" length="13.40" shape="301.60,293.30 301.60,306.70"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" disallow="pedestrian" speed="6.68" length="9.58" shape="301.60,293.30 301.41,296.93 300.83,299.52 299.86,301.08 298.50,301.60"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" disallow="pedestrian" speed="6.68" length="9.58" shape="298.50,298.40 299.86,298.92 300.83,300.47 301.41,303.07 301.60,306.70"/>
    </edge>
    <edge id=":C_c0" function="crossing" crossingEdges="CN">
        <lane id=":C_c0_0" index="0" allow="pedestrian" speed="2.78" length="3.20" width="4.00" shape="303.20,304.70 300.00,304.70" outlineShape="303.20,306.70 300.00,306.70 298.50,303.20 298.50,305.20 300.00,306.70 300.00,302.70 303.20,302.70"/>
    </edge>
    <edge id=":C_w0" function="walkingarea">
        <lane id=":C_w0_0" index="0" allow="pedestrian" speed="2.78" length="9.03" width="4.00" shape="303.20,302.70 303.20,306.70 305.20,306.70 305.20,293.30 303.20,293.30"/>
    </edge>
    <edge id=":C_w2" function="walkingarea">
        <lane id=":C_w2_0" index="0" allow="pedestrian" speed="2.78" length="1.58" width="4.00" shape="298.50,303.20 298.50,305.20 300.00,306.70 299.96,305.63 299.83,304.76 299.62,304.08 299.33,303.59 298.96,303.30"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="0.00,296.80 0.00,294.80 0.00,305.20 0.00,303.20"/>
    </edge>

    <edge id="CN" from="C" to="N" priority="3">
        <lane id="CN_0" index="0" allow="pedestrian" speed="13.90" length="293.30" width="2.00" shape="304.20,306.70 304.20,600.00"/>
        <lane id="CN_1" index="1" disallow="pedestrian" speed="13.90" length="293.30" shape="301.60,306.70 301.60,600.00"/>
    </edge>
    <edge id="CW" from="C" to="W" priority="1">
        <lane id="CW_0" index="0" allow="pedestrian" speed="13.90" length="298.50" width="2.00" shape="298.50,304.20 0.00,304.20"/>
        <lane id="CW_1" index="1" disallow="pedestrian" speed="13.90" length="298.50" shape="298.50,301.60 0.00,301.60"/>
    </edge>
    <edge id="SC" from="S" to="C" priority="3">
        <lane id="SC_0" index="0" allow="pedestrian" speed="13.90" length="293.30" width="2.00" shape="304.20,0.00 304.20,293.30"/>
        <lane id="SC_1" index="1" disallow="pedestrian" speed="13.90" length="293.30" shape="301.60,0.00 301.60,293.30"/>
    </edge>
    <edge id="WC" from="W" to="C" priority="1">
        <lane id="WC_0" index="0" allow="pedestrian" speed="13.90" length="298.50" width="2.00" shape="0.00,295.80 298.50,295.80"/>
        <lane id="WC_1" index="1" disallow="pedestrian" speed="13.90" length="298.50" shape="0.00,298.40 298.50,298.40"/>
    </edge>

    <junction id="C" type="priority" x="300.00" y="300.00" incLanes="SC_0 SC_1 WC_0 WC_1 :C_w0_0" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_c0_0" shape="300.00,306.70 305.20,306.70 305.20,293.30 300.00,293.30 299.83,294.13 299.62,294.43 299.33,294.63 298.96,294.76 298.50,294.80 298.50,305.20 299.33,305.37 299.62,305.57 299.83,305.87 299.96,306.24">
        <request index="0" response="1000" foes="1100" cont="0"/>
        <request index="1" response="0000" foes="0100" cont="0"/>
        <request index="2" response="1011" foes="1011" cont="0"/>
        <request index="3" response="0000" foes="0101" cont="0"/>
    </junction>
    <junction id="N" type="dead_end" x="300.00" y="600.00" incLanes="CN_0 CN_1" intLanes="" shape="305.20,600.00 300.00,600.00"/>
    <junction id="S" type="dead_end" x="300.00" y="0.00" incLanes="" intLanes="" shape="300.00,0.00 305.20,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="300.00" incLanes="CW_0 CW_1" intLanes="" shape="0.00,300.00 0.00,305.20 0.00,300.00"/>

    <connection from="SC" to="CN" fromLane="1" toLane="1" via=":C_0_0" dir="s" state="m"/>
    <connection from="SC" to="CW" fromLane="1" toLane="1" via=":C_1_0" dir="l" state="M"/>
    <connection from="WC" to="CN" fromLane="1" toLane="1" via=":C_2_0" dir="l" state="m"/>

    <connection from=":C_0" to="CN" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_1" to="CW" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_2" to="CN" fromLane="0" toLane="1" dir="l" state="M"/>

    <connection from=":C_c0" to=":C_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w0" to=":C_c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w0" to="CN" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="SC" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w2" to="CW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="WC" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="CW" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
</net>
