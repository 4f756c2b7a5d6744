
<scene version="3.0.0">
    <default name="res" value="8"/>
    <default name="albedo" value="0.8"/>
    <default name="size" value="10"/>
    <default name="ox" value="0"/>
    <default name="radiance" value="1"/>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="$ox, 5, 0" target="$ox, 0, 0" up="0, 0, -1"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
        </film>
    </sensor>
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="$size"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse" id="white">
            <rgb name="reflectance" value="$albedo"/>
        </bsdf>
    </shape>
    <emitter type="constant">
        <rgb name="radiance" value="$radiance"/>
    </emitter>
</scene>
