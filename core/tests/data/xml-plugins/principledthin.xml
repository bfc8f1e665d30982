<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's principledthin: a green leaf-like sheet that lets diffuse light through
     (diff_trans 1.2, sheen), a clear rough sheet (spec_trans 0.7, eta 1.45, spec_tint),
     and a thin principled floor with a bitmap base colour, under a sky and an area light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.1, 3.6" target="0, 0.45, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
        </transform>
        <bsdf type="principledthin">
            <texture type="bitmap" name="base_color">
                <string name="filename" value="checker.png"/>
            </texture>
            <float name="roughness" value="0.8"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.4" y="0.45"/>
            <rotate y="1" angle="35"/>
            <translate x="-0.55" y="0.45" z="0"/>
        </transform>
        <bsdf type="principledthin">
            <rgb name="base_color" value="0.3, 0.7, 0.2"/>
            <float name="diff_trans" value="1.2"/>
            <float name="roughness" value="0.6"/>
            <float name="sheen" value="0.3"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.4" y="0.45"/>
            <rotate y="1" angle="-30"/>
            <translate x="0.55" y="0.45" z="0"/>
        </transform>
        <bsdf type="principledthin">
            <rgb name="base_color" value="0.9, 0.8, 0.7"/>
            <float name="spec_trans" value="0.7"/>
            <float name="roughness" value="0.25"/>
            <float name="eta" value="1.45"/>
            <float name="spec_tint" value="0.3"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="120"/>
            <scale value="0.5"/>
            <translate y="2.0" z="1.0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="10, 10, 10"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.4, 0.45, 0.5"/>
    </emitter>
</scene>
