// Regenerates the checked-in follower scene, models/follower_scene.xml, from the code
// (FollowerWorld with the default config, with its "start" keyframe). Not a test: the test
// FollowerWorld.CheckedInSceneFileIsTheGeneratedSceneAndLoads only compares the file with the
// generated scene and never writes it. Run after a deliberate change to the scene and review the
// diff before committing it (docs/testing.md, "Golden files"):
//
//   ninja -C <build> write_follower_scene && <build>/tests/sim/write_follower_scene [path]
//
// path defaults to <source>/models/follower_scene.xml.
#include <cstdio>
#include <exception>
#include <fstream>
#include <string>

#include "sim/follower_world.hpp"

int main(int argc, char** argv) {
  if (argc > 2) {
    std::fprintf(stderr, "usage: %s [output.xml]\n", argv[0]);
    return 2;
  }
  const std::string path = argc == 2
                               ? std::string(argv[1])
                               : std::string(OPENMASTER_SOURCE_DIR) + "/models/follower_scene.xml";
  try {
    const openmaster::sim::FollowerWorld world;
    const std::string xml = world.scene_xml(true);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << xml;
    out.close();
    if (!out) {
      std::fprintf(stderr, "write_follower_scene: cannot write %s\n", path.c_str());
      return 1;
    }
    std::printf("wrote %s (%zu bytes)\n", path.c_str(), xml.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_follower_scene: %s\n", e.what());
    return 1;
  }
  return 0;
}
