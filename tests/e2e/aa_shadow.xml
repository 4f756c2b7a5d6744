<!-- A white diffuse plane (y = 0) under a constant environment with a small square floating
     above it, seen from above: the square's shadow varies across some pixels of the plane and not
     across others, for test_precompute's adaptive-pattern checks. -->
<scene version="3.0.0">
    <default name="res" value="16"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 5, 0.01" target="0, 0, 0" up="0, 0, -1"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
        </film>
    </sensor>
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="10"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse" id="white">
            <rgb name="reflectance" value="0.8"/>
        </bsdf>
    </shape>
    <shape type="rectangle" id="square">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="-90"/>
            <translate y="0.3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5"/>
        </bsdf>
    </shape>
    <emitter type="constant">
        <rgb name="radiance" value="1"/>
    </emitter>
</scene>
