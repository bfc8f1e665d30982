<?xml version="1.0" encoding="utf-8"?>
<!-- A leaf cut out of a rectangle by a `mask` BSDF's opacity bitmap, over a floor that shows
     its shadow (with the holes) under an area light, and the sky through the holes. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 2.6" target="0, 0.3, 0" up="0, 1, 0"/>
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
            <rgb name="reflectance" value="0.7, 0.7, 0.7"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-75"/>
            <scale value="0.8"/>
            <translate y="0.6"/>
        </transform>
        <bsdf type="mask">
            <texture type="bitmap" name="opacity">
                <string name="filename" value="mask.png"/>
            </texture>
            <bsdf type="twosided">
                <bsdf type="diffuse">
                    <rgb name="reflectance" value="0.2, 0.6, 0.15"/>
                </bsdf>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <scale value="0.3"/>
            <translate y="2.0"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="20, 20, 20"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.3, 0.35, 0.4"/>
    </emitter>
</scene>
