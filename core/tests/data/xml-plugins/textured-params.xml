<?xml version="1.0" encoding="utf-8"?>
<!-- Textures on parameters other than a diffuse reflectance: a rough conductor floor whose
     alpha is a checkerboard (0.1 and 0.4) and whose specular_reflectance is a bitmap, a
     frosted pane with a checkerboard alpha, a smooth plastic panel whose coat's
     specular_reflectance is a checkerboard, under an area light and a sky. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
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
        <bsdf type="roughconductor">
            <string name="material" value="Cu"/>
            <string name="distribution" value="ggx"/>
            <texture type="checkerboard" name="alpha">
                <float name="color0" value="0.1"/>
                <float name="color1" value="0.4"/>
                <transform name="to_uv">
                    <scale value="4"/>
                </transform>
            </texture>
            <texture type="bitmap" name="specular_reflectance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.45"/>
            <rotate y="1" angle="20"/>
            <translate x="-0.6" y="0.5" z="0"/>
        </transform>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <texture type="checkerboard" name="alpha">
                <float name="color0" value="0.15"/>
                <float name="color1" value="0.4"/>
                <transform name="to_uv">
                    <scale value="3"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.45"/>
            <rotate y="1" angle="-20"/>
            <translate x="0.6" y="0.5" z="0"/>
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.2, 0.4, 0.8"/>
            <texture type="checkerboard" name="specular_reflectance">
                <rgb name="color0" value="1, 1, 1"/>
                <rgb name="color1" value="0.1, 0.1, 0.1"/>
                <transform name="to_uv">
                    <scale value="3"/>
                </transform>
            </texture>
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
