<?xml version="1.0" encoding="utf-8"?>
<!-- A PLY grid of quads whose diffuse reflectance is each face's colour (the
     `mesh_attribute` texture `face_color`), under a sky and a small area light. -->
<scene version="3.0.0">
    <path value="meshes"/>
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 2.0, 2.4" target="0, 0, 0" up="0, 1, 0"/>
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

    <shape type="ply">
        <string name="filename" value="faces.ply"/>
        <bsdf type="diffuse">
            <texture type="mesh_attribute" name="reflectance">
                <string name="name" value="face_color"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <scale value="0.5"/>
            <translate x="-0.5" y="1.5" z="0.3"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="6, 6, 6"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.4, 0.45, 0.5"/>
    </emitter>
</scene>
