<?xml version="1.0" encoding="utf-8"?>
<!-- Texture coordinates and tangents of Mitsuba's analytic shapes: a bitmap on a sphere as
     placed, on a sphere turned about two axes, on a cylinder turned onto its side, and a
     brushed (anisotropic) conductor on a turned sphere, whose tangent follows the sphere's
     own axes; on a diffuse floor under an area light and a sky. -->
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

    <bsdf type="diffuse" id="checker">
        <texture type="bitmap" name="reflectance">
            <string name="filename" value="checker.png"/>
        </texture>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.4, 0.4, 0.4"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.9" y="0.35" z="0.2"/>
        <float name="radius" value="0.35"/>
        <ref id="checker"/>
    </shape>

    <shape type="sphere">
        <transform name="to_world">
            <rotate x="1" angle="70"/>
            <rotate z="1" angle="35"/>
            <scale value="0.35"/>
            <translate x="-0.05" y="0.35" z="0.45"/>
        </transform>
        <ref id="checker"/>
    </shape>

    <shape type="cylinder">
        <point name="p0" x="0" y="0" z="-0.4"/>
        <point name="p1" x="0" y="0" z="0.4"/>
        <float name="radius" value="0.25"/>
        <transform name="to_world">
            <rotate y="1" angle="75"/>
            <translate x="0.5" y="1.15" z="-0.6"/>
        </transform>
        <ref id="checker"/>
    </shape>

    <shape type="sphere">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <rotate y="1" angle="30"/>
            <scale value="0.35"/>
            <translate x="0.85" y="0.35" z="0.2"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.35"/>
            <float name="alpha_v" value="0.03"/>
        </bsdf>
    </shape>

    <shape type="cube">
        <transform name="to_world">
            <rotate y="1" angle="30"/>
            <rotate x="1" angle="20"/>
            <scale value="0.22"/>
            <translate x="-0.55" y="1.1" z="-0.5"/>
        </transform>
        <ref id="checker"/>
    </shape>

    <shape type="disk">
        <transform name="to_world">
            <rotate z="1" angle="40"/>
            <rotate x="1" angle="-35"/>
            <scale value="0.35"/>
            <translate x="0.3" y="0.6" z="-1.0"/>
        </transform>
        <ref id="checker"/>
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
