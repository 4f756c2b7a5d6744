
<scene version="3.0.0">
    <default name="res" value="48"/>
    <default name="envfile" value="env.exr"/>
    <sensor type="perspective">
        <float name="fov" value="38"/>
        <transform name="to_world">
            <lookat origin="0.5, 1.0, 4.5" target="0.2, 0.1, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
        </film>
    </sensor>
    <shape type="sphere">
        <float name="radius" value="1"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6, 0.5, 0.4"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.3" y="0.8" z="0.6"/>
        <float name="radius" value="0.4"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.3, 0.6, 0.3"/>
        </bsdf>
    </shape>
    <emitter type="envmap">
        <string name="filename" value="$envfile"/>
        <transform name="to_world">
            <rotate y="1" angle="30"/>
        </transform>
    </emitter>
</scene>
