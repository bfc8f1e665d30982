<?xml version="1.0" encoding="utf-8"?>
<!-- Glass and metal through a thin lens, for photonfarm's importer test: an included file of
     BSDFs, a two-sided floor, a glass sphere, a thin glass pane, a rough conductor sphere, a
     cube, a disk light and a dim constant sky; the lens focuses on the glass sphere. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <include filename="materials.xml"/>

    <integrator type="path">
        <integer name="max_depth" value="-1"/>
    </integrator>

    <sensor type="thinlens">
        <float name="fov" value="45"/>
        <float name="aperture_radius" value="0.08"/>
        <float name="focus_distance" value="3.2"/>
        <transform name="to_world">
            <lookat origin="0, 1, 3.5" target="0, 0.2, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="128"/>
            <integer name="height" value="128"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="floor"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.55" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <ref id="glass"/>
    </shape>
    <shape type="sphere">
        <transform name="to_world">
            <scale value="0.45"/>
            <translate x="0.6" y="0.45" z="-0.3"/>
        </transform>
        <ref id="metal"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.4"/>
            <rotate y="1" angle="-35"/>
            <translate x="-0.35" y="0.4" z="1.1"/>
        </transform>
        <ref id="pane"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.25"/>
            <rotate y="1" angle="30"/>
            <translate x="0.2" y="0.25" z="0.9"/>
        </transform>
        <ref id="blue"/>
    </shape>
    <shape type="disk">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="90"/>
            <translate x="0.3" y="2.5" z="0.5"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="12, 11, 9"/>
        </emitter>
    </shape>
    <emitter type="constant">
        <rgb name="radiance" value="0.15, 0.18, 0.25"/>
    </emitter>
</scene>
