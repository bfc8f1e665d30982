<?xml version="1.0" encoding="utf-8"?>
<!-- Textures on the remaining texturable parameters: a rough conductor floor whose
     alpha_u is a checkerboard (alpha_v a number) and whose eta is a checkerboard (k a number),
     a frosted pane with a checkerboard specular_transmittance, a thin sheet with a bitmap
     specular_transmittance, a smooth glass sphere that reflects and transmits in different
     colours, a mirror whose k is a checkerboard, and a thin principled sheet whose eta is a
     2 × 2 EXR bitmap (1.2 and 2.0), under an area light and a sky. -->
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
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <texture type="checkerboard" name="alpha_u">
                <float name="color0" value="0.15"/>
                <float name="color1" value="0.5"/>
                <transform name="to_uv">
                    <scale value="4"/>
                </transform>
            </texture>
            <float name="alpha_v" value="0.25"/>
            <texture type="checkerboard" name="eta">
                <rgb name="color0" value="0.2, 0.9, 0.6"/>
                <rgb name="color1" value="0.95, 0.5, 0.3"/>
                <transform name="to_uv">
                    <scale value="3"/>
                </transform>
            </texture>
            <rgb name="k" value="3.0, 2.5, 2.0"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.4" y="0.45"/>
            <rotate y="1" angle="25"/>
            <translate x="-0.9" y="0.5" z="-0.2"/>
        </transform>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
            <texture type="checkerboard" name="specular_transmittance">
                <rgb name="color0" value="1.0, 0.5, 0.2"/>
                <rgb name="color1" value="0.2, 0.6, 1.0"/>
                <transform name="to_uv">
                    <scale value="3"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.4" y="0.45"/>
            <rotate y="1" angle="-25"/>
            <translate x="0.9" y="0.5" z="-0.2"/>
        </transform>
        <bsdf type="thindielectric">
            <rgb name="specular_reflectance" value="0.5, 0.5, 0.5"/>
            <texture type="bitmap" name="specular_transmittance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.0" y="0.35" z="0.5"/>
        <float name="radius" value="0.35"/>
        <bsdf type="dielectric">
            <rgb name="specular_reflectance" value="1.0, 0.3, 0.3"/>
            <rgb name="specular_transmittance" value="0.6, 0.9, 1.0"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.35" y="0.35"/>
            <translate x="-0.2" y="0.6" z="-1.0"/>
        </transform>
        <bsdf type="conductor">
            <rgb name="eta" value="0.2, 0.3, 0.4"/>
            <texture type="checkerboard" name="k">
                <rgb name="color0" value="0.5, 0.8, 1.0"/>
                <rgb name="color1" value="1.0, 0.6, 0.2"/>
                <transform name="to_uv">
                    <scale value="2"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.3" y="0.3"/>
            <rotate y="1" angle="-10"/>
            <translate x="0.45" y="1.1" z="-0.8"/>
        </transform>
        <bsdf type="principledthin">
            <rgb name="base_color" value="0.8, 0.6, 0.3"/>
            <float name="roughness" value="0.3"/>
            <float name="spec_trans" value="0.6"/>
            <texture type="bitmap" name="eta">
                <string name="filename" value="eta.exr"/>
                <string name="filter_type" value="nearest"/>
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
