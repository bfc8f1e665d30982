<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's rough plastic (GGX): a red sphere with α 0.15 and the default coat, a blue
     mesh sphere with α 0.4, nonlinear=true, a denser coat and a tinted specular colour, on a textured rough plastic floor (α 0.25), under a
     sky and an area light whose reflections show the coat's Fresnel. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.1, 3.6" target="0, 0.45, 0" up="0, 1, 0"/>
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
            <scale value="3"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.25"/>
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.55" y="0.45" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.8, 0.1, 0.1"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <scale value="0.9"/>
            <translate x="0.55" y="0.45" z="0"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.4"/>
            <rgb name="diffuse_reflectance" value="0.2, 0.5, 0.9"/>
            <rgb name="specular_reflectance" value="1.0, 0.8, 0.5"/>
            <float name="int_ior" value="1.7"/>
            <boolean name="nonlinear" value="true"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="120"/>
            <scale value="0.5"/>
            <translate y="2.0" z="1.0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="10, 10, 10"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.4, 0.45, 0.5"/>
    </emitter>
</scene>
