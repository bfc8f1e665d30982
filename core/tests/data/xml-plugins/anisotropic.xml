<?xml version="1.0" encoding="utf-8"?>
<!-- Anisotropic roughness: a brushed gold sphere (roughconductor, alpha_u 0.4 along the
     sphere's φ, alpha_v 0.05), a principled sphere mesh without texture coordinates
     (anisotropic 0.9: the tangent is Duff et al.'s basis of each face normal), a frosted glass
     sphere stretched the other way (roughdielectric, alpha_u 0.03, alpha_v 0.3), on a brushed
     aluminium floor (a rectangle: the tangent along its u), under a sky and an area light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 1.3, 3.6" target="0, 0.4, 0" up="0, 1, 0"/>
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
            <rotate y="1" angle="30"/>
            <scale value="3"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.25"/>
            <float name="alpha_v" value="0.02"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.8" y="0.4" z="0"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.4"/>
            <float name="alpha_v" value="0.05"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <scale value="0.8"/>
            <translate x="0" y="0.4" z="-0.3"/>
        </transform>
        <bsdf type="principled">
            <rgb name="base_color" value="0.3, 0.6, 0.9"/>
            <float name="metallic" value="0.8"/>
            <float name="roughness" value="0.4"/>
            <float name="anisotropic" value="0.9"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.8" y="0.4" z="0"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <float name="int_ior" value="1.5"/>
            <float name="alpha_u" value="0.03"/>
            <float name="alpha_v" value="0.3"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="120"/>
            <scale value="0.5"/>
            <translate y="2.2" z="0.8"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="12, 12, 12"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.4, 0.45, 0.5"/>
    </emitter>
</scene>
