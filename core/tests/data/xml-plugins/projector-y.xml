<?xml version="1.0" encoding="utf-8"?>
<!-- projector.xml with the field of view given along the image's height (fov_axis y: the
     width follows from the 8 × 4 image's aspect). The projector emitter: an 8 × 4 image (a bright top row, a blue corner bottom right)
     projected at an angle onto a diffuse floor and a wall, seen beside a rough gold sphere
     that reflects it. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="0, 1.4, 3.6" target="0, 0.6, 0" up="0, 1, 0"/>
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

    <emitter type="projector">
        <texture type="bitmap" name="irradiance">
            <string name="filename" value="projector.png"/>
        </texture>
        <float name="scale" value="1.5"/>
        <float name="fov" value="25"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="1.2, 2.0, 2.0" target="-0.2, 0.4, -0.6" up="0, 1, 0"/>
        </transform>
    </emitter>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6, 0.6, 0.6"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <translate z="-1.2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.7, 0.7"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.9" y="0.4" z="0.1"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>
</scene>
