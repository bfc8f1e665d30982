<?xml version="1.0" encoding="utf-8"?>
<!-- Instancing: a shapegroup of a mesh sphere (rough plastic) and a cube (gold), placed three
     times (rotated, stretched unevenly, mirrored), and a shapegroup of a glass sphere over a
     diffuse disk, placed twice at different uniform scales (the glass's caustics need the
     instanced sphere as a projection target), on a floor under an area light and a sky. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 3.8" target="0, 0.35, 0" up="0, 1, 0"/>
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

    <bsdf type="roughplastic" id="red">
        <rgb name="diffuse_reflectance" value="0.7, 0.2, 0.15"/>
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.2"/>
    </bsdf>

    <shape type="shapegroup" id="pair">
        <shape type="obj">
            <string name="filename" value="meshes/sphere.obj"/>
            <transform name="to_world">
                <scale value="0.5"/>
            </transform>
            <ref id="red"/>
        </shape>
        <shape type="cube">
            <transform name="to_world">
                <scale value="0.15"/>
                <translate x="0.45" y="0.3" z="0"/>
            </transform>
            <bsdf type="roughconductor">
                <string name="material" value="Au"/>
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.15"/>
            </bsdf>
        </shape>
    </shape>

    <shape type="shapegroup" id="lens">
        <shape type="sphere">
            <point name="center" x="0" y="0.45" z="0"/>
            <float name="radius" value="0.25"/>
            <bsdf type="dielectric"/>
        </shape>
        <shape type="disk">
            <transform name="to_world">
                <rotate x="1" angle="-90"/>
                <scale value="0.4"/>
                <translate y="0.01"/>
            </transform>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.8, 0.8, 0.6"/>
            </bsdf>
        </shape>
    </shape>

    <shape type="instance">
        <ref id="pair"/>
        <transform name="to_world">
            <rotate y="1" angle="40"/>
            <translate x="-1.0" y="0.25" z="-0.2"/>
        </transform>
    </shape>
    <shape type="instance">
        <ref id="pair"/>
        <transform name="to_world">
            <scale x="1.3" y="0.6" z="0.9"/>
            <translate x="0.1" y="0.15" z="-0.9"/>
        </transform>
    </shape>
    <shape type="instance">
        <ref id="pair"/>
        <transform name="to_world">
            <scale x="-0.8" y="0.8" z="0.8"/>
            <translate x="1.05" y="0.2" z="-0.3"/>
        </transform>
    </shape>
    <shape type="instance">
        <ref id="lens"/>
        <transform name="to_world">
            <translate x="-0.35" y="0" z="0.6"/>
        </transform>
    </shape>
    <shape type="instance">
        <ref id="lens"/>
        <transform name="to_world">
            <rotate y="1" angle="25"/>
            <scale value="0.7"/>
            <translate x="0.55" y="0" z="0.8"/>
        </transform>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="110"/>
            <scale value="0.4"/>
            <translate y="2.3" z="0.6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="20, 20, 20"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.3, 0.33, 0.38"/>
    </emitter>
</scene>
