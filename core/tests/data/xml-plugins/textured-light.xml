<?xml version="1.0" encoding="utf-8"?>
<!-- An area light whose radiance is an image (a checker), over a grey floor and a white
     wall that it lights in its pattern; the light is seen directly too. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="0, 1.0, 3.2" target="0, 0.6, 0" up="0, 1, 0"/>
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

    <bsdf type="diffuse" id="grey">
        <rgb name="reflectance" value="0.6, 0.6, 0.6"/>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="2"/>
        </transform>
        <ref id="grey"/>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="2"/>
            <translate z="-1.2"/>
        </transform>
        <ref id="grey"/>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="60"/>
            <scale value="0.7"/>
            <translate y="1.4" z="0.2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <texture type="bitmap" name="radiance">
                <string name="filename" value="checker.png"/>
            </texture>
        </emitter>
    </shape>
</scene>
