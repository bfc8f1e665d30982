<?xml version="1.0" encoding="utf-8"?>
<!-- Textures on the principled BSDFs' weights (read as scalars, Mitsuba's eval_1): a floor
     whose roughness is a checkerboard and whose metallic is a bitmap's luminance, a panel with
     a checkerboard of spec_trans, a thin principled panel with a bitmap diff_trans. -->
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
        <bsdf type="principled">
            <texture type="bitmap" name="base_color">
                <string name="filename" value="checker.png"/>
            </texture>
            <texture type="checkerboard" name="roughness">
                <float name="color0" value="0.15"/>
                <float name="color1" value="0.8"/>
                <transform name="to_uv">
                    <scale x="3" y="3"/>
                </transform>
            </texture>
            <texture type="bitmap" name="metallic">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.4" y="0.45"/>
            <rotate y="1" angle="35"/>
            <translate x="-0.55" y="0.45" z="0"/>
        </transform>
        <bsdf type="principled">
            <rgb name="base_color" value="0.9, 0.45, 0.25"/>
            <float name="roughness" value="0.3"/>
            <texture type="checkerboard" name="spec_trans">
                <float name="color0" value="0.0"/>
                <float name="color1" value="0.9"/>
                <transform name="to_uv">
                    <scale x="4" y="2"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.4" y="0.45"/>
            <rotate y="1" angle="-30"/>
            <translate x="0.55" y="0.45" z="0"/>
        </transform>
        <bsdf type="principledthin">
            <rgb name="base_color" value="0.6, 0.8, 0.3"/>
            <texture type="bitmap" name="diff_trans">
                <string name="filename" value="checker.png"/>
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
