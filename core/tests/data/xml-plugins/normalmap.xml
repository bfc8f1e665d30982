<?xml version="1.0" encoding="utf-8"?>
<!-- Normal and bump mapping: a floor bumped by a height map (8-bit, sRGB-decoded as Mitsuba
     does without raw), a rough aluminium panel and a diffuse one whose normals come from a
     raw tangent-space normal map of four pyramids, under an area light and a sky. No texel's
     mapped normal faces away from the camera (where Mitsuba mirrors it and photonfarm
     shades black: docs/scene-format.md). -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 4.0" target="0, 0.45, 0" up="0, 1, 0"/>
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
        <bsdf type="bumpmap">
            <texture type="bitmap">
                <string name="filename" value="height.png"/>
            </texture>
            <float name="scale" value="0.04"/>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.6, 0.6, 0.6"/>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.5"/>
            <rotate y="1" angle="20"/>
            <translate x="-0.6" y="0.55" z="0"/>
        </transform>
        <bsdf type="normalmap">
            <texture name="normalmap" type="bitmap">
                <boolean name="raw" value="true"/>
                <string name="filename" value="normals.png"/>
            </texture>
            <bsdf type="roughconductor">
                <string name="material" value="Al"/>
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.15"/>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.5"/>
            <rotate y="1" angle="-20"/>
            <translate x="0.6" y="0.55" z="0"/>
        </transform>
        <bsdf type="normalmap">
            <texture name="normalmap" type="bitmap">
                <boolean name="raw" value="true"/>
                <string name="filename" value="normals.png"/>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.7, 0.5, 0.3"/>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="120"/>
            <scale value="0.5"/>
            <translate x="0.5" y="2.0" z="1.2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="12, 12, 12"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.4, 0.45, 0.5"/>
    </emitter>
</scene>
