<scene version="3.0.0">
<default name="a" value="0.5"/>
<bsdf type="twosided" id="two"><bsdf type="roughconductor"><string name="distribution" value="beckmann"/>
<float name="alpha" value="$a"/></bsdf></bsdf>
<sensor type="perspective"><float name="fov" value="45"/><string name="fov_axis" value="y"/>
<float name="near_clip" value="0.1"/><float name="far_clip" value="100"/>
<transform name="to_world"><matrix value="1 0 0 0 0 1 0 0 0 0 1 5 0 0 0 1"/></transform>
<film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="8"/></film></sensor>
<shape type="obj"><string name="filename" value="mesh.obj"/><ref id="two"/>
<transform name="to_world"><rotate z="1" angle="45"/><scale x="2" y="1" z="1"/></transform></shape>
<shape type="ply"><string name="filename" value="mesh.ply"/><boolean name="flip_normals" value="true"/>
<bsdf type="diffuse"><float name="reflectance" value="0.3"/></bsdf></shape>
<shape type="obj"><string name="filename" value="tri.obj"/><boolean name="face_normals" value="true"/></shape>
<emitter type="constant"><rgb name="radiance" value="1, 0.5, 0.25"/></emitter>
</scene>