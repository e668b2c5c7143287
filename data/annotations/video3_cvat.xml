<?xml version="1.0" encoding="utf-8"?>
<!-- Instrument outlines on frames 0, 40 and 80 of ../shared/data/real/video3.mp4 (854x480), in
     CVAT for video 1.1. Drawn by hand on magnified frames with a 25 px grid; boundaries are good
     to about 5 px, the thin hook wires of frame 40 to about 3 px. Every visible instrument part
     is outlined; parts outside the circular field stop are left out. Used as the other-video
     evaluation set of the real-frame segmenter (scripts/real_eval_sets.sh). -->
<annotations>
  <version>1.1</version>
  <meta>
    <task>
      <name>video3 instruments</name>
      <size>81</size>
      <mode>interpolation</mode>
      <labels>
        <label><name>instrument</name></label>
      </labels>
      <original_size><width>854</width><height>480</height></original_size>
    </task>
  </meta>
  <track id="0" label="instrument" source="manual">
    <!-- the wide shaft entering at the top left -->
    <polygon frame="0" outside="0" occluded="0" keyframe="1" z_order="0"
             points="248,0;348,100;504,256;510,268;500,278;496,276;348,176;280,116;196,40;239,0"/>
    <polygon frame="40" outside="0" occluded="0" keyframe="1" z_order="0"
             points="238,0;300,52;400,140;507,250;510,262;500,277;493,275;360,183;182,55;200,20"/>
    <polygon frame="80" outside="0" occluded="0" keyframe="1" z_order="0"
             points="198,36;337,137;431,231;458,258;466,268;455,281;445,278;431,269;337,181;160,95"/>
  </track>
  <track id="1" label="instrument" source="manual">
    <!-- the wide shaft's jaws -->
    <polygon frame="0" outside="0" occluded="0" keyframe="1" z_order="0"
             points="495,265;520,268;570,293;565,302;520,292;495,282"/>
    <polygon frame="40" outside="0" occluded="0" keyframe="1" z_order="0"
             points="493,263;510,268;550,288;548,298;530,296;495,280"/>
    <polygon frame="80" outside="0" occluded="0" keyframe="1" z_order="0"
             points="455,265;480,272;525,288;522,296;470,288;450,280"/>
  </track>
  <track id="2" label="instrument" source="manual">
    <!-- the thin shaft entering at the top -->
    <polygon frame="0" outside="0" occluded="0" keyframe="1" z_order="0"
             points="458,0;500,0;445,110;425,150;396,148;410,110"/>
    <polygon frame="40" outside="0" occluded="0" keyframe="1" z_order="0"
             points="515,0;548,0;487,172;472,198;448,198;450,168"/>
    <polygon frame="80" outside="0" occluded="0" keyframe="1" z_order="0"
             points="365,0;415,0;377,100;362,150;345,150;350,100"/>
  </track>
  <track id="3" label="instrument" source="manual">
    <!-- the thin instrument's working end below the wide shaft: a jaw (frame 0), the hook's
         outer leg (frame 40), the end showing under the wide shaft (frame 80) -->
    <polygon frame="0" outside="0" occluded="0" keyframe="1" z_order="0"
             points="378,205;388,208;352,325;340,328;337,320"/>
    <polygon frame="40" outside="0" occluded="0" keyframe="1" z_order="0"
             points="418,232;424,234;402,301;396,298"/>
    <polygon frame="80" outside="0" occluded="0" keyframe="1" z_order="0"
             points="318,195;328,197;324,230;316,228"/>
  </track>
  <track id="4" label="instrument" source="manual">
    <!-- frame 0: the second jaw's visible piece; frame 40: the hook's inner leg and its bend -->
    <polygon frame="0" outside="0" occluded="0" keyframe="1" z_order="0"
             points="380,228;392,226;394,238;384,240"/>
    <polygon frame="40" outside="0" occluded="0" keyframe="1" z_order="0"
             points="448,200;455,203;428,292;426,297;404,305;396,296;420,290"/>
    <polygon frame="80" outside="1" occluded="0" keyframe="1" z_order="0" points="0,0;1,0;1,1"/>
  </track>
</annotations>
