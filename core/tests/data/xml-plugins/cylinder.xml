<?xml version="1.0" encoding="utf-8"?>
<!-- Cylinders as Mitsuba defines them (open tubes between p0 and p1): a standing diffuse
     one, a lying mirror one whose smooth curvature reflects the floor, and a short one with
     inward normals (flip_normals) whose inside is lit and whose outside is black. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 1.5, 3.4" target="0, 0.35, 0" up="0, 1, 0"/>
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
            <scale value="2.5"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="cylinder">
        <point name="p0" x="-0.8" y="0" z="-0.3"/>
        <point name="p1" x="-0.8" y="1.1" z="-0.3"/>
        <float name="radius" value="0.3"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.5, 0.8"/>
        </bsdf>
    </shape>

    <shape type="cylinder">
        <float name="radius" value="0.25"/>
        <transform name="to_world">
            <scale z="1.3"/>
            <rotate y="1" angle="70"/>
            <translate x="-0.3" y="0.26" z="0.5"/>
        </transform>
        <bsdf type="conductor"/>
    </shape>

    <shape type="cylinder">
        <point name="p0" x="0.8" y="0" z="-0.1"/>
        <point name="p1" x="0.8" y="0.5" z="-0.1"/>
        <float name="radius" value="0.35"/>
        <boolean name="flip_normals" value="true"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.6, 0.3"/>
        </bsdf>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="1.0, 1.0, 1.0"/>
    </emitter>
</scene>
