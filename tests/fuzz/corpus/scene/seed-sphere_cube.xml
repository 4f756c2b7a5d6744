
<scene version="3.0.0">
    <default name="res" value="48"/>
    <default name="envfile" value="env.exr"/>
    <default name="envscale" value="0.7"/>
    <default name="envangle" value="60"/>
    <default name="alpha" value="0.3"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 2.2, 4.5" target="0, -0.3, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="2.5"/>
            <rotate x="1" angle="-90"/>
            <translate y="-1"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.55, 0.4"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.8" y="-0.3" z="0"/>
        <float name="radius" value="0.7"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.3, 0.2"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate y="1" angle="30"/>
            <translate x="0.9" y="-0.5" z="0.2"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="$alpha"/>
            <string name="material" value="none"/>
            <rgb name="specular_reflectance" value="0.9, 0.8, 0.6"/>
        </bsdf>
    </shape>
    <emitter type="envmap">
        <string name="filename" value="$envfile"/>
        <float name="scale" value="$envscale"/>
        <transform name="to_world">
            <rotate x="1" angle="10"/>
            <rotate y="1" angle="$envangle"/>
        </transform>
    </emitter>
</scene>
