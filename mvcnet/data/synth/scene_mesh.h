// A scene's true surfaces as a labelled triangle mesh (mvcnet-synth writes it as each
// scene's mesh.ply): the room's walls, floor and ceiling facing into the room and every
// box's six faces facing out, four vertices per face, so every vertex carries the label
// of its face. The reference mvcnet-map's maps are scored against.
#pragma once

#include "mvcnet/data/synth/scene.h"
#include "mvcnet/io/ply.h"

namespace mvcnet::data::synth {

io::LabelledMesh scene_mesh(const Scene& scene);

}  // namespace mvcnet::data::synth
