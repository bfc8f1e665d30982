<?xml version="1.0" encoding="utf-8"?>
<!-- Textures as Mitsuba's users write them: a checkerboard floor scaled by to_uv (the
     tutorial scenes' floor), and a wall whose bitmap is read raw (no sRGB decoding), with
     nearest-neighbour lookups, mirrored outside [0, 1] and mapped by to_uv; a sphere whose
     reflectance is a rawconstant. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 1.3, 3.3" target="0, 0.5, 0" up="0, 1, 0"/>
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
            <scale value="2"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.8, 0.75, 0.7"/>
                <rgb name="color1" value="0.1, 0.15, 0.3"/>
                <transform name="to_uv">
                    <scale x="4" y="3"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="1.2" y="0.8"/>
            <translate y="0.8" z="-1.0"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
                <boolean name="raw" value="true"/>
                <string name="filter_type" value="nearest"/>
                <string name="wrap_mode" value="mirror"/>
                <transform name="to_uv">
                    <scale x="1.5" y="1.25"/>
                    <translate x="-0.25"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.75" y="0.3" z="0.3"/>
        <float name="radius" value="0.3"/>
        <bsdf type="diffuse">
            <texture type="rawconstant" name="reflectance">
                <vector name="value" x="0.7" y="0.25" z="0.1"/>
            </texture>
        </bsdf>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="1.0, 1.0, 1.0"/>
    </emitter>
</scene>
