<?xml version="1.0" encoding="utf-8"?>
<!-- A mesh in Mitsuba's serialized format: the second shape (shape_index 1) of a file holding
     two, a torus in double precision with its own normals and texture coordinates (a checker
     on it), beside the same file's first shape, a triangle, as a mirror. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.1, 2.2" target="0, 0.15, 0" up="0, 1, 0"/>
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
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>

    <shape type="serialized">
        <string name="filename" value="meshes/two.serialized"/>
        <integer name="shape_index" value="1"/>
        <transform name="to_world">
            <rotate x="1" angle="20"/>
            <translate y="0.16"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="serialized">
        <string name="filename" value="meshes/two.serialized"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <translate x="-0.7" y="0.0" z="-0.6"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="conductor"/>
        </bsdf>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="1.0, 1.0, 1.0"/>
    </emitter>

    <emitter type="point">
        <point name="position" x="0.6" y="1.6" z="1.0"/>
        <rgb name="intensity" value="3, 3, 3"/>
    </emitter>
</scene>
