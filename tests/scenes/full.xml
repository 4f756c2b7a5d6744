<!-- Every supported element once: test_scene checks counts, transforms, materials, notes and
     the camera against this file; line numbers matter to the notes it expects. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="64"/>
    <default name="albedo" value="0.25"/>
    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 2, 8" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="48"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>
    <bsdf type="twosided" id="white">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="$albedo"/>
        </bsdf>
    </bsdf>
    <bsdf type="roughconductor" id="metal">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.3"/>
        <string name="material" value="none"/>
        <rgb name="specular_reflectance" value="0.9, 0.8, 0.7"/>
    </bsdf>
    <shape type="obj" id="quad">
        <string name="filename" value="meshes/quad.obj"/>
        <transform name="to_world">
            <scale value="2"/>
            <rotate y="1" angle="90"/>
            <translate x="1" y="2" z="3"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="ply" id="pyramid">
        <string name="filename" value="meshes/pyramid.ply"/>
        <transform name="to_world">
            <scale x="1" y="2" z="1"/>
        </transform>
        <ref name="bsdf" id="metal"/>
    </shape>
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="10"/>
            <rotate x="1" angle="-90"/>
            <translate y="-1"/>
        </transform>
    </shape>
    <shape type="cube" id="box">
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <matrix value="0.5 0 0 -3  0 0.5 0 0  0 0 0.5 0  0 0 0 1"/>
        </transform>
        <bsdf type="roughconductor">
            <float name="alpha" value="0.2"/>
            <rgb name="eta" value="0.2, 0.9, 1.1"/>
            <rgb name="k" value="3.9, 2.4, 2.2"/>
        </bsdf>
    </shape>
    <shape type="sphere" id="ball">
        <point name="center" x="0" y="1" z="0"/>
        <float name="radius" value="0.5"/>
    </shape>
    <emitter type="envmap">
        <string name="filename" value="sky.hdr"/>
        <float name="scale" value="2"/>
        <transform name="to_world">
            <rotate y="1" angle="90"/>
        </transform>
    </emitter>
</scene>
