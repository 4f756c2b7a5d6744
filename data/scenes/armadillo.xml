<!-- CGAL's armadillo (data/meshes/armadillo.off, 52,000 triangles, scaled to height 1 with
     smooth vertex normals into data/.cache/armadillo.ply by tools/aa_table.py) in a glossy
     roughconductor (GGX, alpha 0.15, Fresnel 1) on a diffuse plane under a Blender HDRI: fine
     geometry, glossy highlights and contact shadows for the adaptive pixel pattern
     (docs/PRECOMPUTE.md). Mitsuba 3 renders the same file. -->
<scene version="3.0.0">
    <default name="res" value="128"/>
    <default name="env" value="../hdri/courtyard.exr"/>
    <default name="mesh" value="../.cache/armadillo.ply"/>
    <default name="spp" value="64"/>

    <integrator type="direct"/>

    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="1.5, 0.9, 2.3" target="0, 0.45, 0" up="0, 1, 0"/>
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
        <string name="filename" value="$mesh"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <string name="material" value="none"/>
            <rgb name="specular_reflectance" value="0.9, 0.75, 0.45"/>
        </bsdf>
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

    <emitter type="envmap">
        <string name="filename" value="$env"/>
    </emitter>
</scene>
