<?xml version="1.0" encoding="utf-8"?>
<!-- A twosided BSDF with two different sides, as Mitsuba users write leaves and signs: an
     orange diffuse front and a rough copper back. One panel shows the camera its front, the
     other its back; a third panel uses the front BSDF alone (one-sided) and is seen from
     behind, so it is black. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="0, 1.0, 3.4" target="0, 0.6, 0" up="0, 1, 0"/>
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

    <bsdf type="diffuse" id="orange">
        <rgb name="reflectance" value="0.8, 0.45, 0.1"/>
    </bsdf>

    <bsdf type="twosided" id="sign">
        <ref id="orange"/>
        <bsdf type="roughconductor">
            <string name="material" value="Cu"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.3"/>
        </bsdf>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.6"/>
            <rotate y="1" angle="25"/>
            <translate x="-0.75" y="0.65" z="0"/>
        </transform>
        <ref id="sign"/>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.6"/>
            <rotate y="1" angle="155"/>
            <translate x="0.45" y="0.65" z="-0.2"/>
        </transform>
        <ref id="sign"/>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.25" y="0.3"/>
            <rotate y="1" angle="180"/>
            <translate x="1.25" y="0.35" z="0.4"/>
        </transform>
        <ref id="orange"/>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.6, 0.6, 0.65"/>
    </emitter>

    <emitter type="point">
        <point name="position" x="0.5" y="2.2" z="2.0"/>
        <rgb name="intensity" value="6, 6, 6"/>
    </emitter>
</scene>
