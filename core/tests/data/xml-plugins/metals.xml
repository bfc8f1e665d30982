<?xml version="1.0" encoding="utf-8"?>
<!-- Named metals and a complex index: a smooth gold sphere, a rough copper one and a rough
     conductor plate given by eta and k, over a checker floor under a uniform sky: the
     conductor Fresnel from the centre of each sphere to its rim. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.0, 4.0" target="0, 0.45, 0" up="0, 1, 0"/>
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
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.6" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="conductor">
            <string name="material" value="Au"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.6" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="roughconductor">
            <string name="material" value="Cu"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="1.2" y="0.4"/>
            <translate y="0.4" z="-1.2"/>
        </transform>
        <bsdf type="roughconductor">
            <rgb name="eta" value="1.66, 0.88, 0.52"/>
            <rgb name="k" value="9.22, 6.27, 4.84"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.1"/>
        </bsdf>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="1.0, 0.95, 0.9"/>
    </emitter>
</scene>
