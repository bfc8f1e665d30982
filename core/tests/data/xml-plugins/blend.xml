<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's blendbsdf: a floor whose checkerboard weight switches between a diffuse and a
     rough copper conductor, a sphere mixing a red rough plastic (65%) with rough gold (35%),
     and a mesh sphere half smooth glass, half blue diffuse, under a sky and an area light.
     Not a smooth conductor in the blend: Mitsuba 3.9.1's blendbsdf sampling loses energy
     with a delta child beside a non-delta one (materials/blend.rs says how much). -->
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
        <bsdf type="blendbsdf">
            <texture type="checkerboard" name="weight">
                <float name="color0" value="0.1"/>
                <float name="color1" value="0.9"/>
                <transform name="to_uv">
                    <scale x="4" y="4"/>
                </transform>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.7, 0.7, 0.6"/>
            </bsdf>
            <bsdf type="roughconductor">
                <string name="material" value="Cu"/>
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.2"/>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.55" y="0.45" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="blendbsdf">
            <float name="weight" value="0.35"/>
            <bsdf type="roughplastic">
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.2"/>
                <rgb name="diffuse_reflectance" value="0.8, 0.1, 0.1"/>
            </bsdf>
            <bsdf type="roughconductor">
                <string name="material" value="Au"/>
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.08"/>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <scale value="0.9"/>
            <translate x="0.55" y="0.45" z="0"/>
        </transform>
        <bsdf type="blendbsdf">
            <float name="weight" value="0.5"/>
            <bsdf type="dielectric"/>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.2, 0.5, 0.9"/>
            </bsdf>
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
