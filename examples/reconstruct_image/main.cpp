// reconstruct_image MODEL.safetensors IMAGE OUT.glb|obj|ply|off [DEVICE]: one image to a mesh
// with rayonet's public API.
#include <cstdio>
#include <exception>
#include <rayonet/rayonet.hpp>

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) {
    std::fprintf(stderr, "usage: %s MODEL.safetensors IMAGE OUT.glb|obj|ply|off [DEVICE]\n", argv[0]);
    return 2;
  }
  try {
    rayonet::Reconstructor reconstructor(argv[1], argc == 5 ? argv[4] : "");
    const rayonet::ReconstructionResult result = reconstructor.reconstruct(argv[2]);
    result.write_mesh(argv[3]);
    std::printf("rayonet %s on %s: %s: %zu vertices, %zu faces\n", RAYONET_VERSION,
                reconstructor.device_name().c_str(), argv[3], result.mesh.vertices.size(), result.mesh.faces.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reconstruct_image: %s\n", e.what());
    return 1;
  }
  return 0;
}
