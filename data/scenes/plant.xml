<!-- A plant (data/meshes/plant.ply, made by data/make_plant.py from data/fetch.sh) casting sun
     shadows onto a glossy sphere (roughconductor, GGX alpha 0.15), a diffuse box and a diffuse
     ground, under Blender's sunrise HDRI turned so that its sun stands 35 degrees high in +X:
     the glossy, high-frequency-shadow case of Ng et al. 2003. Mitsuba 3 renders this same file:
       mitsuba -m scalar_rgb -D res=128 data/scenes/plant.xml
     relight reads it as well: relight precompute data/scenes/plant.xml -D res=128 -o plant.wlt -->
<scene version="3.0.0">
    <default name="res" value="512"/>
    <default name="env" value="../hdri/sunrise.exr"/>
    <default name="spp" value="64"/>
    <default name="plant" value="../meshes/plant.ply"/>

    <integrator type="direct"/>

    <sensor type="perspective">
        <float name="fov" value="38"/>
        <transform name="to_world">
            <lookat origin="1.7, 2.0, 3.1" target="-0.1, 0.3, 0" up="0, 1, 0"/>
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

    <!-- The occluder: thin leaves on stems, green on both sides. -->
    <shape type="ply">
        <string name="filename" value="$plant"/>
        <transform name="to_world">
            <translate x="0.45" z="0.05"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.18, 0.42, 0.12"/>
            </bsdf>
        </bsdf>
    </shape>

    <!-- Glossy: a metal sphere in the plant's shadow (the Fresnel term of material "none", 1, tinted by
         specular_reflectance: a coloured eta, k would not factor into albedo x scalar transport). -->
    <shape type="sphere">
        <point name="center" x="-0.45" y="0.38" z="-0.4"/>
        <float name="radius" value="0.38"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="specular_reflectance" value="0.9, 0.86, 0.78"/>
        </bsdf>
    </shape>

    <!-- Diffuse: a box beside it. -->
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.28" y="0.28" z="0.28"/>
            <rotate y="1" angle="25"/>
            <translate x="-0.3" y="0.28" z="0.5"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.62, 0.5"/>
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

    <!-- sunrise.exr's sun is at (-0.578, 0.138, 0.804), 7.9 degrees high: turned about Y into
         +X, then raised about Z to 35 degrees. -->
    <emitter type="envmap">
        <string name="filename" value="$env"/>
        <transform name="to_world">
            <rotate y="1" angle="125.7"/>
            <rotate z="1" angle="27.1"/>
        </transform>
    </emitter>
</scene>
