<?xml version="1.0" encoding="utf-8"?>
<!-- Spectra written as wavelength:value pairs and an .spd file: a reflectance (D65-weighted,
     clamped), a spectral area light (unweighted), a conductor's eta and k, and a uniform
     spectrum as an emitter's radiance (equal-energy white, not grey), each reduced to RGB as
     Mitsuba's rgb variants do. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 1.2, 3.4" target="0, 0.45, 0" up="0, 1, 0"/>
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
            <spectrum name="reflectance" value="400:0.15, 480:0.55, 560:0.6, 640:0.25, 700:0.2"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-0.55" y="0.45" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="diffuse">
            <spectrum name="reflectance" filename="spectra.spd"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.55" y="0.45" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughconductor">
            <spectrum name="eta" value="400:1.2, 550:0.6, 700:0.25"/>
            <spectrum name="k" value="400:2.0, 550:3.0, 700:4.5"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <scale value="0.5"/>
            <translate y="1.8" z="0.3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <spectrum name="radiance" value="400:2, 500:6, 600:9, 700:12"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <spectrum name="radiance" value="0.3"/>
    </emitter>
</scene>
