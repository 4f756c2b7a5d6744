
<scene version="3.0.0">
    <default name="width" value="40"/>
    <default name="height" value="30"/>
    <default name="radiance" value="1"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 0.8, 4" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
        </film>
    </sensor>
    <shape type="sphere">
        <float name="radius" value="1"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6, 0.5, 0.4"/>
        </bsdf>
    </shape>
    <emitter type="constant">
        <rgb name="radiance" value="$radiance"/>
    </emitter>
</scene>
