
<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world">
            <lookat origin="0, 0.5, 0" target="0, -1, 0.2" up="0, 0, -1"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="6"/>
            <integer name="height" value="4"/>
        </film>
    </sensor>
    <shape type="cube">
        <transform name="to_world">
            <scale value="2"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.5"/>
            </bsdf>
        </bsdf>
    </shape>
    <emitter type="constant"/>
</scene>
