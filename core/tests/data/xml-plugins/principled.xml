<?xml version="1.0" encoding="utf-8"?>
<!-- Mitsuba's principled BSDF: a copper-tinted sphere (metallic 0.6, roughness 0.35, clearcoat,
     sheen, specular tint), a mesh sphere of rough transmissive stuff (spec_trans 0.8, eta 1.45),
     and a textured floor (roughness 0.7, flatness 0.5, specular 0.3), under a sky and an area
     light. -->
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
        <bsdf type="principled">
            <texture type="bitmap" name="base_color">
                <string name="filename" value="checker.png"/>
            </texture>
            <float name="roughness" value="0.7"/>
            <float name="flatness" value="0.5"/>
            <float name="specular" value="0.3"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.55" y="0.45" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="principled">
            <rgb name="base_color" value="0.9, 0.45, 0.25"/>
            <float name="metallic" value="0.6"/>
            <float name="roughness" value="0.35"/>
            <float name="spec_tint" value="0.5"/>
            <float name="sheen" value="0.6"/>
            <float name="sheen_tint" value="0.4"/>
            <float name="clearcoat" value="0.8"/>
            <float name="clearcoat_gloss" value="0.6"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <scale value="0.9"/>
            <translate x="0.55" y="0.45" z="0"/>
        </transform>
        <bsdf type="principled">
            <rgb name="base_color" value="0.6, 0.8, 0.95"/>
            <float name="spec_trans" value="0.8"/>
            <float name="eta" value="1.45"/>
            <float name="roughness" value="0.3"/>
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
