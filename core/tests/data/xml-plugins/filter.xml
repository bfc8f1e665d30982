<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's default pixel filter: the film names no rfilter, so pixels are Gaussian-
     weighted (stddev 0.5, radius 2) over their neighbours' samples. A fine checker floor and a
     sphere's silhouette against a bright wall make the blur visible. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.4, 3.2" target="0, 0.3, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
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

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="2"/>
            <translate z="-1.0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.8, 0.8"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.1" y="0.4" z="0"/>
        <float name="radius" value="0.4"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.1, 0.15, 0.5"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <scale value="0.4"/>
            <translate x="0.6" y="1.8" z="0.6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="12, 11, 10"/>
        </emitter>
    </shape>
</scene>
