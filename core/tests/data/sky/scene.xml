<?xml version="1.0" encoding="utf-8"?>
<!-- An OBJ pyramid and a plastic-free diffuse floor under the test sky (sky.exr, turned 30°
     about +Y), for photonfarm's importer test. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="-1"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="2.2, 1.6, 3" target="0, 0.3, 0" up="0, 1, 0"/>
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

    <shape type="obj">
        <string name="filename" value="pyramid.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate y="1" angle="20"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.75, 0.55, 0.3"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="2.5"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6, 0.6, 0.6"/>
        </bsdf>
    </shape>
    <emitter type="envmap">
        <string name="filename" value="sky.exr"/>
        <float name="scale" value="1.2"/>
        <transform name="to_world">
            <rotate y="1" angle="30"/>
        </transform>
    </emitter>
</scene>
