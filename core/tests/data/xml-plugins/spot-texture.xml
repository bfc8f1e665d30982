<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's spot light with a `texture`: the 8 × 4 projector image spread over the
     cone's square (u along the spot's x, v down along its y), times the linear falloff,
     on a floor and a wall; a second spot with a checker image seen at a grazing angle. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="55"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 3.2" target="0, 0.4, 0" up="0, 1, 0"/>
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

    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.7, 0.7, 0.7"/>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="2.5"/>
        </transform>
        <ref id="white"/>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="2.5"/>
            <translate z="-1.2"/>
        </transform>
        <ref id="white"/>
    </shape>

    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="-0.6, 2.2, 0.8" target="-0.4, 0, -0.2" up="0, 1, 0"/>
        </transform>
        <rgb name="intensity" value="12, 10, 8"/>
        <float name="cutoff_angle" value="35"/>
        <float name="beam_width" value="25"/>
        <texture type="bitmap" name="texture">
            <string name="filename" value="projector.png"/>
        </texture>
    </emitter>

    <emitter type="spot">
        <texture type="bitmap" name="texture">
            <string name="filename" value="checker.png"/>
        </texture>
        <transform name="to_world">
            <lookat origin="1.0, 1.0, 1.5" target="0.6, 0.6, -1.2" up="0, 1, 0"/>
        </transform>
        <rgb name="intensity" value="4, 6, 10"/>
        <float name="cutoff_angle" value="25"/>
    </emitter>
</scene>
