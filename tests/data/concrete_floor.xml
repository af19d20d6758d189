<scene version="2.1.0">
    <!-- One flat face of ITU concrete (P.2040 gives its law to 100 GHz), 1 m thick: the material test's scene. -->
    <bsdf type="itu-radio-material" id="mat-itu_concrete">
        <string name="type" value="concrete"/>
        <float name="thickness" value="1.0"/>
    </bsdf>
    <shape type="rectangle" id="mesh-floor">
        <transform name="to_world"><scale x="50" y="50" z="1"/></transform>
        <ref id="mat-itu_concrete" name="bsdf"/>
    </shape>
</scene>
