<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T15:19:12.880377+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmp7ww7ldw6/n.nod.xml"/>
        <edge-files value="/tmp/tmp7ww7ldw6/n.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/wt-lanes/networks/scenarios/abort/net.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,700.00,0.00" origBoundary="0.00,0.00,700.00,0.00" projParameter="!"/>

    <edge id="WE" from="W" to="E" priority="-1">
        <lane id="WE_0" index="0" speed="13.90" length="700.00" shape="0.00,-4.80 700.00,-4.80"/>
        <lane id="WE_1" index="1" speed="13.90" length="700.00" shape="0.00,-1.60 700.00,-1.60"/>
    </edge>

    <junction id="E" type="dead_end" x="700.00" y="0.00" incLanes="WE_0 WE_1" intLanes="" shape="700.00,-6.40 700.00,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>

</net>
