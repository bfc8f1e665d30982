<?xml version="1.0" encoding="utf-8"?>
<!-- A mirror sphere mesh without normals (Mitsuba computes smooth, angle-weighted vertex
     normals for it) over a checker floor under a uniform sky. Written as Mitsuba's own
     scenes are: a search <path> for the meshes, the integrator chosen by a parameter inside
     a `moment` wrapper. -->
<scene version="3.0.0">
    <path value="meshes"/>
    <default name="spp" value="64"/>
    <default name="res" value="64"/>
    <default name="integrator" value="path"/>

    <integrator type="moment">
        <integrator type="$integrator">
            <integer name="max_depth" value="6"/>
        </integrator>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="35"/>
        <transform name="to_world">
            <lookat origin="0, 1.2, 3.5" target="0, 0.35, 0" up="0, 1, 0"/>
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
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.8, 0.9, 1.0"/>
    </emitter>

    <shape type="obj">
        <string name="filename" value="sphere.obj"/>
        <transform name="to_world">
            <translate y="0.5"/>
        </transform>
        <bsdf type="conductor">
            <string name="material" value="none"/>
        </bsdf>
    </shape>
</scene>
