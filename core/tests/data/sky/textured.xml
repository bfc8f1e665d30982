<?xml version="1.0" encoding="utf-8"?>
<!-- Bitmap textures under the test sky, for photonfarm's importer test: a checker PNG on a
     rectangle floor and on an OBJ quad with texture coordinates standing on it. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="-1"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="1.5, 1.8, 3.2" target="0, 0.4, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="128"/>
            <integer name="height" value="128"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="checker">
        <texture type="bitmap" name="reflectance">
            <string name="filename" value="checker.png"/>
        </texture>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1.5"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="checker"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="quad.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate y="1" angle="25"/>
            <translate x="-0.2" y="0.6" z="-0.4"/>
        </transform>
        <ref id="checker"/>
    </shape>
    <emitter type="envmap">
        <string name="filename" value="sky.exr"/>
        <transform name="to_world">
            <rotate y="1" angle="30"/>
        </transform>
    </emitter>
</scene>
