<?xml version="1.0" encoding="utf-8"?>
<!-- Included by glass-metal.xml: BSDFs by id. -->
<scene version="3.0.0">
    <bsdf type="dielectric" id="glass">
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1.0"/>
    </bsdf>
    <bsdf type="thindielectric" id="pane">
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1.0"/>
    </bsdf>
    <bsdf type="roughconductor" id="metal">
        <string name="material" value="none"/>
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.15"/>
    </bsdf>
    <bsdf type="twosided" id="floor">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.7, 0.65"/>
        </bsdf>
    </bsdf>
    <bsdf type="diffuse" id="blue">
        <spectrum name="reflectance" value="0.4"/>
    </bsdf>
</scene>
