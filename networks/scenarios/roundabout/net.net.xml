<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T10:02:21.250658+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmp4tivaa5x/n.nod.xml"/>
        <edge-files value="/tmp/tmp4tivaa5x/n.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/wt-rules/networks/scenarios/roundabout/net.net.xml"/>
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

    <edge id=":RE_0" function="internal">
        <lane id=":RE_0_0" index="0" speed="6.89" length="8.72" shape="331.75,301.60 329.50,301.92 327.74,302.89 326.48,304.51 325.72,306.78"/>
    </edge>
    <edge id=":RE_1" function="internal">
        <lane id=":RE_1_0" index="0" speed="6.89" length="8.72" shape="325.72,293.22 326.48,295.49 327.74,297.11 329.50,298.08 331.75,298.40"/>
    </edge>
    <edge id=":RE_2" function="internal">
        <lane id=":RE_2_0" index="0" speed="8.33" length="13.65" shape="325.72,293.22 326.27,296.72 326.45,300.00 326.27,303.28 325.72,306.78"/>
    </edge>
    <edge id=":RN_0" function="internal">
        <lane id=":RN_0_0" index="0" speed="6.89" length="8.72" shape="298.40,331.75 298.08,329.50 297.11,327.74 295.49,326.48 293.22,325.72"/>
    </edge>
    <edge id=":RN_1" function="internal">
        <lane id=":RN_1_0" index="0" speed="6.89" length="8.72" shape="306.78,325.72 304.51,326.48 302.89,327.74 301.92,329.50 301.60,331.75"/>
    </edge>
    <edge id=":RN_2" function="internal">
        <lane id=":RN_2_0" index="0" speed="8.33" length="13.65" shape="306.78,325.72 303.28,326.27 300.00,326.45 296.72,326.27 293.22,325.72"/>
    </edge>
    <edge id=":RS_0" function="internal">
        <lane id=":RS_0_0" index="0" speed="6.89" length="8.72" shape="301.60,268.25 301.92,270.50 302.89,272.26 304.51,273.52 306.78,274.28"/>
    </edge>
    <edge id=":RS_1" function="internal">
        <lane id=":RS_1_0" index="0" speed="6.89" length="8.72" shape="293.22,274.28 295.49,273.52 297.11,272.26 298.08,270.50 298.40,268.25"/>
    </edge>
    <edge id=":RS_2" function="internal">
        <lane id=":RS_2_0" index="0" speed="8.33" length="13.65" shape="293.22,274.28 296.72,273.73 300.00,273.55 303.28,273.73 306.78,274.28"/>
    </edge>
    <edge id=":RW_0" function="internal">
        <lane id=":RW_0_0" index="0" speed="6.89" length="8.72" shape="274.28,306.78 273.52,304.51 272.26,302.89 270.50,301.92 268.25,301.60"/>
    </edge>
    <edge id=":RW_1" function="internal">
        <lane id=":RW_1_0" index="0" speed="8.33" length="13.65" shape="274.28,306.78 273.73,303.28 273.55,300.00 273.73,296.72 274.28,293.22"/>
    </edge>
    <edge id=":RW_2" function="internal">
        <lane id=":RW_2_0" index="0" speed="6.89" length="8.72" shape="268.25,298.40 270.50,298.08 272.26,297.11 273.52,295.49 274.28,293.22"/>
    </edge>

    <edge id="Ein" from="E" to="RE" priority="-1">
        <lane id="Ein_0" index="0" speed="13.90" length="268.25" shape="600.00,301.60 331.75,301.60"/>
    </edge>
    <edge id="Eout" from="RE" to="E" priority="-1">
        <lane id="Eout_0" index="0" speed="13.90" length="268.25" shape="331.75,298.40 600.00,298.40"/>
    </edge>
    <edge id="Nin" from="N" to="RN" priority="-1">
        <lane id="Nin_0" index="0" speed="13.90" length="268.25" shape="298.40,600.00 298.40,331.75"/>
    </edge>
    <edge id="Nout" from="RN" to="N" priority="-1">
        <lane id="Nout_0" index="0" speed="13.90" length="268.25" shape="301.60,331.75 301.60,600.00"/>
    </edge>
    <edge id="Sin" from="S" to="RS" priority="-1">
        <lane id="Sin_0" index="0" speed="13.90" length="268.25" shape="301.60,0.00 301.60,268.25"/>
    </edge>
    <edge id="Sout" from="RS" to="S" priority="-1">
        <lane id="Sout_0" index="0" speed="13.90" length="268.25" shape="298.40,268.25 298.40,0.00"/>
    </edge>
    <edge id="Win" from="W" to="RW" priority="-1">
        <lane id="Win_0" index="0" speed="13.90" length="268.25" shape="0.00,298.40 268.25,298.40"/>
    </edge>
    <edge id="Wout" from="RW" to="W" priority="-1">
        <lane id="Wout_0" index="0" speed="13.90" length="268.25" shape="268.25,301.60 0.00,301.60"/>
    </edge>
    <edge id="rEN" from="RE" to="RN" priority="-1" shape="325.00,300.00 324.79,303.26 324.15,306.47 323.10,309.57 321.65,312.50 319.83,315.22 317.68,317.68 315.22,319.83 312.50,321.65 309.57,323.10 306.47,324.15 303.26,324.79 300.00,325.00">
        <lane id="rEN_0" index="0" speed="8.33" length="28.06" shape="325.72,306.78 325.70,306.88 324.58,310.18 323.04,313.30 321.10,316.20 318.81,318.81 316.20,321.10 313.30,323.04 310.18,324.58 306.88,325.70 306.78,325.72"/>
    </edge>
    <edge id="rNW" from="RN" to="RW" priority="-1" shape="300.00,325.00 296.74,324.79 293.53,324.15 290.43,323.10 287.50,321.65 284.78,319.83 282.32,317.68 280.17,315.22 278.35,312.50 276.90,309.57 275.85,306.47 275.21,303.26 275.00,300.00">
        <lane id="rNW_0" index="0" speed="8.33" length="28.06" shape="293.22,325.72 293.12,325.70 289.82,324.58 286.70,323.04 283.80,321.10 281.19,318.81 278.90,316.20 276.96,313.30 275.42,310.18 274.30,306.88 274.28,306.78"/>
    </edge>
    <edge id="rSE" from="RS" to="RE" priority="-1" shape="300.00,275.00 303.26,275.21 306.47,275.85 309.57,276.90 312.50,278.35 315.22,280.17 317.68,282.32 319.83,284.78 321.65,287.50 323.10,290.43 324.15,293.53 324.79,296.74 325.00,300.00">
        <lane id="rSE_0" index="0" speed="8.33" length="28.06" shape="306.78,274.28 306.88,274.30 310.18,275.42 313.30,276.96 316.20,278.90 318.81,281.19 321.10,283.80 323.04,286.70 324.58,289.82 325.70,293.12 325.72,293.22"/>
    </edge>
    <edge id="rWS" from="RW" to="RS" priority="-1" shape="275.00,300.00 275.21,296.74 275.85,293.53 276.90,290.43 278.35,287.50 280.17,284.78 282.32,282.32 284.78,280.17 287.50,278.35 290.43,276.90 293.53,275.85 296.74,275.21 300.00,275.00">
        <lane id="rWS_0" index="0" speed="8.33" length="28.06" shape="274.28,293.22 274.30,293.12 275.42,289.82 276.96,286.70 278.90,283.80 281.19,281.19 283.80,278.90 286.70,276.96 289.82,275.42 293.12,274.30 293.22,274.28"/>
    </edge>

    <junction id="E" type="dead_end" x="600.00" y="300.00" incLanes="Eout_0" intLanes="" shape="600.00,300.00 600.00,296.80 600.00,300.00"/>
    <junction id="N" type="dead_end" x="300.00" y="600.00" incLanes="Nout_0" intLanes="" shape="300.00,600.00 303.20,600.00 300.00,600.00"/>
    <junction id="RE" type="priority" x="325.00" y="300.00" incLanes="Ein_0 rSE_0" intLanes=":RE_0_0 :RE_1_0 :RE_2_0" shape="331.75,303.20 331.75,296.80 329.62,296.39 328.80,295.88 328.15,295.16 327.66,294.24 327.33,293.11 324.08,293.33 324.97,296.07 325.51,298.19 325.69,300.00 325.51,301.81 324.97,303.93 324.08,306.67 327.33,306.89 328.15,304.84 328.80,304.12 329.62,303.61 330.60,303.30">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="RN" type="priority" x="300.00" y="325.00" incLanes="Nin_0 rEN_0" intLanes=":RN_0_0 :RN_1_0 :RN_2_0" shape="296.80,331.75 303.20,331.75 303.61,329.62 304.12,328.80 304.84,328.15 305.76,327.66 306.89,327.33 306.67,324.08 303.93,324.97 301.81,325.51 300.00,325.69 298.19,325.51 296.07,324.97 293.33,324.08 293.11,327.33 295.16,328.15 295.88,328.80 296.39,329.62 296.70,330.60">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="RS" type="priority" x="300.00" y="275.00" incLanes="Sin_0 rWS_0" intLanes=":RS_0_0 :RS_1_0 :RS_2_0" shape="306.67,275.92 306.89,272.67 304.84,271.85 304.12,271.20 303.61,270.38 303.30,269.40 303.20,268.25 296.80,268.25 296.39,270.38 295.88,271.20 295.16,271.85 294.24,272.34 293.11,272.67 293.33,275.92 296.07,275.03 298.19,274.49 300.00,274.31 301.81,274.49 303.93,275.03">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="RW" type="priority" x="275.00" y="300.00" incLanes="rNW_0 Win_0" intLanes=":RW_0_0 :RW_1_0 :RW_2_0" shape="272.67,306.89 275.92,306.67 275.03,303.93 274.49,301.81 274.31,300.00 274.49,298.19 275.03,296.07 275.92,293.33 272.67,293.11 271.85,295.16 271.20,295.88 270.38,296.39 269.40,296.70 268.25,296.80 268.25,303.20 270.38,303.61 271.20,304.12 271.85,304.84 272.34,305.76">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="100" cont="0"/>
        <request index="2" response="010" foes="010" cont="0"/>
    </junction>
    <junction id="S" type="dead_end" x="300.00" y="0.00" incLanes="Sout_0" intLanes="" shape="300.00,0.00 296.80,0.00 300.00,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="300.00" incLanes="Wout_0" intLanes="" shape="0.00,300.00 0.00,303.20 0.00,300.00"/>

    <connection from="Ein" to="rEN" fromLane="0" toLane="0" via=":RE_0_0" dir="r" state="m" visibility="9.00"/>
    <connection from="Nin" to="rNW" fromLane="0" toLane="0" via=":RN_0_0" dir="r" state="m" visibility="9.00"/>
    <connection from="Sin" to="rSE" fromLane="0" toLane="0" via=":RS_0_0" dir="r" state="m" visibility="9.00"/>
    <connection from="Win" to="rWS" fromLane="0" toLane="0" via=":RW_2_0" dir="r" state="m" visibility="9.00"/>
    <connection from="rEN" to="Nout" fromLane="0" toLane="0" via=":RN_1_0" dir="r" state="M"/>
    <connection from="rEN" to="rNW" fromLane="0" toLane="0" via=":RN_2_0" dir="s" state="M"/>
    <connection from="rNW" to="Wout" fromLane="0" toLane="0" via=":RW_0_0" dir="r" state="M"/>
    <connection from="rNW" to="rWS" fromLane="0" toLane="0" via=":RW_1_0" dir="s" state="M"/>
    <connection from="rSE" to="Eout" fromLane="0" toLane="0" via=":RE_1_0" dir="r" state="M"/>
    <connection from="rSE" to="rEN" fromLane="0" toLane="0" via=":RE_2_0" dir="s" state="M"/>
    <connection from="rWS" to="Sout" fromLane="0" toLane="0" via=":RS_1_0" dir="r" state="M"/>
    <connection from="rWS" to="rSE" fromLane="0" toLane="0" via=":RS_2_0" dir="s" state="M"/>

    <connection from=":RE_0" to="rEN" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RE_1" to="Eout" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RE_2" to="rEN" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RN_0" to="rNW" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RN_1" to="Nout" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RN_2" to="rNW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RS_0" to="rSE" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RS_1" to="Sout" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RS_2" to="rSE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RW_0" to="Wout" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RW_1" to="rWS" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RW_2" to="rWS" fromLane="0" toLane="0" dir="r" state="M"/>

    <roundabout nodes="RE RN RS RW" edges="rEN rNW rSE rWS"/>

</net>
