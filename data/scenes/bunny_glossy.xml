<!-- bunny.xml with a glossy bunny: a GGX roughconductor (alpha 0.2, material "none": Fresnel 1,
     times a copper-like specular_reflectance) on the diffuse ground plane, under city.exr, the
     Blender HDRI with chromaticities (docs/CONVENTIONS.md, "Colour"). Mitsuba 3 renders this file:
       mitsuba -m scalar_rgb -D res=128 data/scenes/bunny_glossy.xml
     relight reads it as well: relight precompute data/scenes/bunny_glossy.xml -o glossy.wlt -->
<scene version="3.0.0">
    <default name="res" value="256"/>
    <default name="env" value="../hdri/city.exr"/>
    <default name="alpha" value="0.2"/>
    <default name="spp" value="64"/>

    <integrator type="direct"/>

    <sensor type="perspective">
        <float name="fov" value="32"/>
        <transform name="to_world">
            <lookat origin="2.2, 1.3, 2.6" target="0, 0.35, 0" up="0, 1, 0"/>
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
        <string name="filename" value="../meshes/bunny.ply"/>
        <transform name="to_world">
            <translate y="0.4934"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="$alpha"/>
            <string name="material" value="none"/>
            <rgb name="specular_reflectance" value="0.95, 0.64, 0.54"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.45, 0.45, 0.45"/>
        </bsdf>
    </shape>

    <emitter type="envmap">
        <string name="filename" value="$env"/>
    </emitter>
</scene>
