<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's default microfacet distribution, Beckmann (no `distribution` given): a rough
     plastic floor, a rough gold sphere, a brushed aluminium panel (alpha_u 0.3, alpha_v 0.05)
     and a frosted glass sphere, under an area light and a sky. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="8"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.4, 4.0" target="0, 0.45, 0" up="0, 1, 0"/>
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
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.25, 0.35, 0.5"/>
            <float name="alpha" value="0.15"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.75" y="0.4" z="0.3"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.4" y="0.45"/>
            <rotate y="1" angle="-25"/>
            <translate x="0.1" y="0.5" z="-0.6"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al"/>
            <float name="alpha_u" value="0.3"/>
            <float name="alpha_v" value="0.05"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.8" y="0.4" z="0.3"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughdielectric">
            <float name="alpha" value="0.25"/>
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
