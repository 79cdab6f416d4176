<!-- bunny_quad_light.txt for Mitsuba 3: the course's 40k bunny on a floor
     under one rectangle light, direct lighting only (one eye ray and one
     light sample with its shadow ray per sample). $mesh, $spp, $size are
     set on the command line (-D). -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="size" value="512"/>
    <integrator type="direct">
        <integer name="emitter_samples" value="1"/>
        <integer name="bsdf_samples" value="0"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="26"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="-0.084519, 0.313242, 0.855356"
                    target="-0.035158, 0.173644, -0.133621" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$size"/>
            <integer name="height" value="$size"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="obj">
        <string name="filename" value="$mesh"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.79, 0.66, 0.44"/>
        </bsdf>
    </shape>
    <!-- The plane y = 0.0667, as a square far larger than the view. -->
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="100"/>
            <translate y="0.0667"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6, 0.6, 0.6"/>
        </bsdf>
    </shape>
    <!-- corner (-0.3, 0.6, 0.1), edges 0.3 along x and z, facing down; the
         radiance is the QuadLight's colour over its area. -->
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <scale x="0.15" y="0.15"/>
            <translate x="-0.15" y="0.6" z="0.25"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="16.7, 16.7, 16.7"/>
        </emitter>
    </shape>
</scene>
