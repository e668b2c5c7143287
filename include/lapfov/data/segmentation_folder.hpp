#pragma once
// EndoVis-style segmentation folders (SPEC §3): DIR/images/<id>.png + DIR/masks/<id>.png,
// mask 0 = background, >0 = instrument tip. Owned by the segmentation work (issue 3).
