<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's spot light: full intensity inside beam_width, falling linearly in angle to zero
     at cutoff_angle, over a floor and a wall that show the ramp; a second spot with the
     default beam width (3/4 of the cutoff). -->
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
        <float name="beam_width" value="10"/>
    </emitter>

    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="1.0, 1.0, 1.5" target="0.6, 0.6, -1.2" up="0, 1, 0"/>
        </transform>
        <rgb name="intensity" value="4, 6, 10"/>
        <float name="cutoff_angle" value="25"/>
    </emitter>
</scene>
