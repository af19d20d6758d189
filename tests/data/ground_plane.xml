<scene version="2.1.0">
    <!-- One flat face, 200 m x 200 m at z = 0, of a material given at the carrier: the reflection test's scene. -->
    <bsdf type="radio-material" id="ground-mat">
        <float name="relative_permittivity" value="5.24"/>
        <float name="conductivity" value="0.46"/>
        <float name="thickness" value="1.0"/>
    </bsdf>
    <shape type="rectangle" id="mesh-ground">
        <transform name="to_world"><scale x="100" y="100" z="1"/></transform>
        <ref id="ground-mat" name="bsdf"/>
    </shape>
</scene>
