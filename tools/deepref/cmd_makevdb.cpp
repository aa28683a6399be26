// `deepref makevdb`: writes the test VDB grids of renderer/volume/vdb_make.h
// (a constant box, a sphere with a density ramp, a noise cloud, a thin sheet),
// so that tests, fuzz seeds and the shipped VDB scene make their .vdb files
// when they need them and none is committed.
#include <iostream>
#include <memory>
#include <string>

#include "common/atomic_file.h"
#include "renderer/volume/vdb_make.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

struct MakeVdbArgs {
  renderer::volume::MakeVdbOptions options;
  std::string output;
};

int run(const MakeVdbArgs& args) {
  AtomicOutputFile out(args.output);
  renderer::volume::writeVdbFile(args.options, out.tempPath());
  out.commit();
  const renderer::volume::MakeVdbOptions& o = args.options;
  std::cout << "wrote " << args.output << ": " << o.kind << ", " << o.valueType << " grid '" << o.gridName << "', "
            << o.resolution << "^3 voxels of " << o.voxelSize << ", density " << o.density << "\n";
  return 0;
}

}  // namespace

Runner declareMakeVdb(CLI::App& app) {
  auto args = std::make_shared<MakeVdbArgs>();
  describe(app,
           "box|sphere|cloud|sheet -o OUT.vdb [--resolution N] [--voxel-size V] [--density D] [--seed S]\n"
           "  [--grid NAME] [--type float|vec3|int] [--half] [--compression C] [--instance NAME]",
           "Writes a .vdb file of one grid (two with --instance) made with the OpenVDB API\n"
           "(docs/volumes.md), centred on the origin: box, a constant density in N^3 voxels filling\n"
           "exactly [-N V/2, N V/2] on each axis;\n"
           "sphere, density * (1 - r/R) inside the sphere of radius R = N V/2; cloud, value noise\n"
           "(--seed) fading out towards that sphere; sheet, the one voxel thick layer of voxels of\n"
           "y index N/2. --type vec3 or int writes a grid of another value type (for broken-input\n"
           "tests). --half stores the values as 16-bit halves; --compression blosc (default), zip,\n"
           "mask or none chooses how OpenVDB compresses them (zip leaves the grid's class unknown,\n"
           "since OpenVDB does not zip fog volumes); --instance NAME adds a second grid NAME that\n"
           "shares the first one's tree (OpenVDB writes it as an instance). The output is written\n"
           "atomically.");
  app.add_option("KIND", args->options.kind, "box, sphere, cloud or sheet")->required();
  app.add_option("-o,--output", args->output, "the .vdb file to write")->required();
  app.add_option("--resolution", args->options.resolution, "voxels along an edge, 1..1024 (default 32)");
  app.add_option("--voxel-size", args->options.voxelSize, "voxel edge in scene units (default 1/32)");
  app.add_option("--density", args->options.density, "the grid's largest value (default 1)");
  app.add_option("--seed", args->options.seed, "the cloud's noise seed (default 0)");
  app.add_option("--grid", args->options.gridName, "the grid's name (default density)");
  app.add_option("--type", args->options.valueType, "float (default), vec3 or int");
  app.add_flag("--half", args->options.halfFloat, "store the values as 16-bit halves");
  app.add_option("--compression", args->options.compression, "blosc (default), zip, mask or none");
  app.add_option("--instance", args->options.instanceName, "add a grid of this name sharing the tree");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
