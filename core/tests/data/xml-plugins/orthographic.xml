<?xml version="1.0" encoding="utf-8"?>
<!-- An orthographic sensor (its to_world scaled to size the view), a non-square film: parallel
     rays show a sphere and a box without perspective over a checker floor, lit by the sky and a
     point light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="orthographic">
        <transform name="to_world">
            <scale value="1.4"/>
            <lookat origin="2.0, 2.2, 3.0" target="0, 0.3, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="72"/>
            <integer name="height" value="56"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="2"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.5" y="0.45" z="0.2"/>
        <float name="radius" value="0.45"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.3, 0.2"/>
        </bsdf>
    </shape>

    <shape type="cube">
        <transform name="to_world">
            <scale value="0.35"/>
            <rotate y="1" angle="30"/>
            <translate x="0.6" y="0.35" z="-0.3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.5, 0.7"/>
        </bsdf>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.6, 0.6, 0.6"/>
    </emitter>

    <emitter type="point">
        <point name="position" x="1.0" y="2.5" z="1.0"/>
        <rgb name="intensity" value="5, 5, 5"/>
    </emitter>
</scene>
