// Stable object ids (issue 10 part 3): objectid = MurmurHash3_x86_32 (seed 0) of the
// object's name, recorded in the manifest with hash scheme "MurmurHash3_32"; unique
// object names in a scene; merge and holdout never relabel an id silently.
//
// Expected ids come from tests/murmur3_reference.py, an independent Python
// MurmurHash3 checked there against the algorithm's published test vectors (its
// table REFERENCE holds the same numbers as kHash below; the ctest
// murmur3_reference fails if the two disagree with the hash).
#include <OpenEXR/ImfDeepScanLineInputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIDManifest.h>
#include <OpenEXR/ImfIDManifestAttribute.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "cli_test_support.h"
#include "deep/exr/deep_exr.h"
#include "deep/merge.h"
#include "renderer/object_ids.h"
#include "renderer/scene/gltf_loader.h"
#include "test_support.h"

namespace deepref {
namespace {

using deepref::testing::runCommand;
using deepref::testing::runDeepref;
using deepref::testing::runDeeprefSplit;
using deepref::testing::SplitResult;
using deepref::testing::scratchDir;
using Table = std::map<uint32_t, std::string>;

// tests/murmur3_reference.py's REFERENCE (printed by `murmur3_reference.py NAME...`).
const std::map<std::string, uint32_t> kHash = {
    {"", 0u},
    {"ball", 1683831748u},
    {"ground", 3316981470u},
    {"tree", 696559717u},
    {"nearLeft", 3194692582u},
    {"farRight", 3439175901u},
    {"node0", 2405097624u},
    {"twin", 3444800112u},
    {"group/node5", 733153473u},
    {"group/twin#4", 2244033424u},
    {"group/twin#7", 3206852463u},
};

TEST(ObjectIdHash, IsMurmurHash3OfTheName) {
  for (const auto& [name, hash] : kHash) EXPECT_EQ(deep::exr::objectIdHash(name), hash) << "'" << name << "'";
}

// A hash that makes the resolution rules visible: "a" hashes to 0, "b" to a#1's id, ...
TEST(AssignObjectIds, ZeroAndCollidingHashesGetNumberedNamesAndWarnings) {
  const std::map<std::string, uint32_t> fake = {{"a", 0},   {"a#1", 5}, {"b", 5},   {"b#1", 7},
                                                {"c", 7},   {"c#1", 0}, {"c#2", 9}, {"d", 11}};
  renderer::Scene scene;
  auto instance = [&](const std::string& name, uint32_t number) {
    renderer::Instance inst;
    inst.name = inst.objectName = name;
    inst.objectId = number;
    scene.instances.push_back(inst);
  };
  instance("a", 1), instance("b", 2), instance("b", 2), instance("d", 3);
  renderer::Volume v;
  v.name = "c", v.objectId = 4;
  scene.volumes.push_back(v);
  renderer::assignObjectIds(scene, [&](const std::string& n) { return fake.at(n); });
  EXPECT_EQ(scene.instances[0].objectId, 5u);
  EXPECT_EQ(scene.instances[0].objectName, "a#1");
  EXPECT_EQ(scene.instances[1].objectId, 7u);  // b's 5 is a#1's: b#1
  EXPECT_EQ(scene.instances[2].objectId, 7u);  // the node's second primitive: the same object
  EXPECT_EQ(scene.instances[2].objectName, "b#1");
  EXPECT_EQ(scene.instances[3].objectId, 11u);
  EXPECT_EQ(scene.instances[3].objectName, "d");
  EXPECT_EQ(scene.volumes[0].objectId, 9u);  // c's 7 is taken, c#1 hashes to 0: c#2
  EXPECT_EQ(scene.volumes[0].objectName, "c#2");
  ASSERT_EQ(scene.warnings.size(), 3u);
  EXPECT_NE(scene.warnings[0].find("'a'"), std::string::npos) << scene.warnings[0];
  EXPECT_NE(scene.warnings[0].find("hashes to 0"), std::string::npos) << scene.warnings[0];
  EXPECT_NE(scene.warnings[1].find("'a#1'"), std::string::npos) << scene.warnings[1];
  EXPECT_NE(scene.warnings[2].find("'c#2'"), std::string::npos) << scene.warnings[2];
}

TEST(AssignObjectIds, TwoObjectsOfOneNameAreTold) {
  renderer::Scene scene;
  for (uint32_t k = 1; k <= 2; ++k) {
    renderer::Instance inst;
    inst.name = "ball", inst.objectId = k;
    scene.instances.push_back(inst);
  }
  renderer::assignObjectIds(scene);
  EXPECT_EQ(scene.instances[0].objectName, "ball");
  EXPECT_EQ(scene.instances[0].objectId, kHash.at("ball"));
  EXPECT_EQ(scene.instances[1].objectName, "ball#1");
  ASSERT_EQ(scene.warnings.size(), 1u);
  EXPECT_NE(scene.warnings[0].find("also the name of another object"), std::string::npos) << scene.warnings[0];
}

// scenes/proofs/abut.gltf with a node tree of missing and repeated names:
//   0 (unnamed, mesh)  1 "twin" (mesh)  2 camera  3 "group" -> 4 "twin" (mesh), 5 (unnamed, mesh)
//   6 "group" -> 7 "twin" (mesh)
std::string namesScene(const std::string& dir) {
  std::ifstream in(std::string(DEEPREF_SOURCE_DIR) + "/scenes/proofs/abut.gltf");
  nlohmann::json g = nlohmann::json::parse(in);
  nlohmann::json camera = g["nodes"][2];
  g["nodes"] = nlohmann::json::array({{{"mesh", 0}},
                                      {{"name", "twin"}, {"mesh", 1}},
                                      camera,
                                      {{"name", "group"}, {"children", {4, 5}}},
                                      {{"name", "twin"}, {"mesh", 0}},
                                      {{"mesh", 1}},
                                      {{"name", "group"}, {"children", {7}}},
                                      {{"name", "twin"}, {"mesh", 0}}});
  g["scenes"] = nlohmann::json::array({{{"name", "all"}, {"nodes", {0, 1, 2, 3, 6}}}});
  const std::string path = dir + "/names.gltf";
  std::ofstream(path) << g.dump();
  return path;
}

TEST(ObjectNames, MissingAndRepeatedNamesBecomeNodePaths) {
  const std::string dir = scratchDir("names");
  renderer::Scene scene = renderer::loadGltf(namesScene(dir));
  std::map<int, std::string> byNode;
  for (const renderer::Instance& inst : scene.instances) byNode[inst.node] = inst.objectName;
  const std::map<int, std::string> want = {
      {0, "node0"}, {1, "twin"}, {4, "group/twin#4"}, {5, "group/node5"}, {7, "group/twin#7"}};
  EXPECT_EQ(byNode, want);
  renderer::assignObjectIds(scene);
  EXPECT_TRUE(scene.warnings.empty());
  for (const renderer::Instance& inst : scene.instances) EXPECT_EQ(inst.objectId, kHash.at(inst.objectName));
}

void expectHashedManifest(const deep::DeepImage& image, const Table& want) {
  ASSERT_TRUE(image.idManifest().count("objectid"));
  EXPECT_EQ(image.idManifest().at("objectid"), want);
  EXPECT_EQ(image.idManifest().hashScheme("objectid"), "MurmurHash3_32");
  const std::vector<std::string>& ids = image.layout().idChannels;
  ASSERT_EQ(ids, std::vector<std::string>{"objectid"});
  std::set<uint32_t> seen(image.allIds().begin(), image.allIds().end());
  for (uint32_t id : seen) EXPECT_TRUE(id == 0 || want.count(id)) << id;
}

std::string render(const std::string& dir, const std::string& stem) {
  const std::string out = dir + "/" + stem + ".exr";
  const auto r = runDeepref("render '" + std::string(DEEPREF_SOURCE_DIR) + "/scenes/proofs/" + stem +
                            ".json' --resolution 48x36 --threads 2 -o '" + out + "'");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  return out;
}

// `deepref info` shows the manifest: each id with its name, and the hash scheme,
// ids from the independent MurmurHash3 (kHash), in JSON and in the text form.
TEST(RenderIds, InfoListsTheManifest) {
  const std::string dir = scratchDir("info");
  const std::string joint = render(dir, "abut");
  const SplitResult j = runDeeprefSplit("info --json '" + joint + "'");
  ASSERT_EQ(j.exitCode, 0) << j.err;
  const nlohmann::json m = nlohmann::json::parse(j.out)["idManifest"];
  ASSERT_EQ(m.size(), 1u) << m.dump();
  const nlohmann::json& group = m.begin().value();
  EXPECT_EQ(group["hashScheme"], "MurmurHash3_32");
  const nlohmann::json expected = {{std::to_string(kHash.at("nearLeft")), "nearLeft"},
                                   {std::to_string(kHash.at("farRight")), "farRight"}};
  EXPECT_EQ(group["names"], expected);
  const SplitResult t = runDeeprefSplit("info '" + joint + "'");
  ASSERT_EQ(t.exitCode, 0) << t.err;
  EXPECT_NE(t.out.find("id manifest:"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find(std::to_string(kHash.at("farRight")) + "  farRight"), std::string::npos) << t.out;
  // A file without ids says so.
  ASSERT_EQ(runDeeprefSplit("testcase --all '" + dir + "/cases'").exitCode, 0);
  const SplitResult none = runDeeprefSplit("info '" + dir + "/cases/overlapA.deep.exr'");
  EXPECT_NE(none.out.find("id manifest:     (none)"), std::string::npos) << none.out;
}

// The paper's split render: abut_a holds nearLeft, abut_b farRight. Before stable ids both
// were objectid 1 and the merge named farRight's samples "nearLeft".
TEST(RenderIds, SplitRendersMergeWithOneIdPerName) {
  const std::string dir = scratchDir("split");
  const std::string a = render(dir, "abut_a"), b = render(dir, "abut_b"), joint = render(dir, "abut");
  const Table both = {{kHash.at("nearLeft"), "nearLeft"}, {kHash.at("farRight"), "farRight"}};
  expectHashedManifest(deep::exr::readDeep(a), {{kHash.at("nearLeft"), "nearLeft"}});
  expectHashedManifest(deep::exr::readDeep(b), {{kHash.at("farRight"), "farRight"}});
  expectHashedManifest(deep::exr::readDeep(joint), both);
  const auto r = runDeepref("merge '" + a + "' '" + b + "' -o '" + dir + "/ab.exr'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(r.output.find("remap"), std::string::npos) << r.output;
  const deep::DeepImage merged = deep::exr::readDeep(dir + "/ab.exr");
  expectHashedManifest(merged, both);
  // Samples keep their object: the ids of the joint render's samples are the merged file's.
  const deep::DeepImage j = deep::exr::readDeep(joint);
  const std::set<uint32_t> jointIds(j.allIds().begin(), j.allIds().end());
  const std::set<uint32_t> mergedIds(merged.allIds().begin(), merged.allIds().end());
  EXPECT_EQ(jointIds, mergedIds);
  // OpenEXR's own reading of the header: one group "objectid", hashed, stable, both names.
  {
    Imf::DeepScanLineInputFile file((dir + "/ab.exr").c_str());
    ASSERT_TRUE(Imf::hasIDManifest(file.header()));
    Imf::IDManifest manifest(Imf::idManifestAttribute(file.header()).value());
    ASSERT_EQ(manifest.size(), 1u);
    EXPECT_EQ(manifest[0].getHashScheme(), Imf::IDManifest::MURMURHASH3_32);
    EXPECT_EQ(manifest[0].getLifetime(), Imf::IDManifest::LIFETIME_STABLE);
    EXPECT_EQ(manifest[0].getEncodingScheme(), Imf::IDManifest::ID_SCHEME);
    EXPECT_EQ(manifest[0].size(), 2u);
    EXPECT_EQ(manifest[0][kHash.at("farRight")], std::vector<std::string>{"farRight"});
  }
  // Other readers take the new manifest.
  if (deepref::testing::haveProgram("oiiotool")) {
    const auto info = runCommand("oiiotool --info -v '" + dir + "/ab.exr'");
    EXPECT_EQ(info.exitCode, 0) << info.output;
    EXPECT_NE(info.output.find("objectid"), std::string::npos) << info.output;
  }
  const std::string dcx = std::string(DEEPREF_SOURCE_DIR) + "/../shared/tools/opendcx/dcxflat";
  if (runCommand("test -x '" + dcx + "'").exitCode == 0) {
    const auto chans = runCommand("'" + dcx + "' chans '" + dir + "/ab.exr'");
    EXPECT_EQ(chans.exitCode, 0) << chans.output;
    EXPECT_NE(chans.output.find("objectid"), std::string::npos) << chans.output;
  }
}

// A file as deepref wrote before stable ids: objectid numbered from 1, manifest hash scheme "none".
std::string oldFile(const std::string& path, const Table& names, const std::vector<uint32_t>& pixelIds) {
  deep::DeepImage image(deep::Box2i::fromSize(int(pixelIds.size()), 1), deep::Box2i::fromSize(4, 1),
                        deep::ChannelLayout{{}, {"objectid"}});
  image.setSampleCounts(std::vector<uint32_t>(pixelIds.size(), 1));
  for (size_t i = 0; i < pixelIds.size(); ++i) {
    deep::PixelRef p = image.pixel(i);
    p.samples[0].z = p.samples[0].zBack = 1.0f + float(i);
    p.samples[0].a = 1.0f, p.samples[0].r = 0.5f;
    p.ids[0] = pixelIds[i];
  }
  image.idManifest()["objectid"] = names;
  deep::exr::writeDeep(path, image);
  EXPECT_EQ(deep::exr::readDeep(path).idManifest().hashScheme("objectid"), "none");
  return path;
}

std::vector<uint32_t> pixelIds(const deep::DeepImage& image) {
  std::vector<uint32_t> ids;
  for (int x = image.dataWindow().minX; x <= image.dataWindow().maxX; ++x)
    for (size_t s = 0; s < image.sampleCount(x, 0); ++s) ids.push_back(image.pixel(x, 0).ids[s]);
  return ids;
}

TEST(MergeIds, AClashIsOneLineNamingBothObjectsAndFilesAndWritesNothing) {
  const std::string dir = scratchDir("clash");
  const std::string a = oldFile(dir + "/a.exr", {{1, "ball"}}, {1});
  const std::string b = oldFile(dir + "/b.exr", {{1, "ground"}}, {1});
  const std::string out = dir + "/out.exr";
  const auto r = deepref::testing::runDeeprefSplit("merge '" + a + "' '" + b + "' -o '" + out + "'");
  EXPECT_NE(r.exitCode, 0);
  const std::vector<std::string> lines = deepref::testing::lines(r.err);
  ASSERT_EQ(lines.size(), 3u) << r.err;  // two "read" progress lines, then the error
  for (const std::string& word : {std::string("error"), std::string("'ball'"), std::string("'ground'"), a, b,
                                  std::string("objectid 1"), std::string("--remap-ids")})
    EXPECT_NE(lines[2].find(word), std::string::npos) << word << " in: " << lines[2];
  EXPECT_FALSE(std::filesystem::exists(out));
  const auto h = runDeepref("holdout '" + a + "' --by '" + b + "' -o '" + out + "'");
  EXPECT_NE(h.exitCode, 0);
  EXPECT_NE(h.output.find("'ground'"), std::string::npos) << h.output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(MergeIds, RemapIdsRenumbersTheLaterFileAndSaysSo) {
  const std::string dir = scratchDir("remap");
  // a: 1 ball, 2 ground. b: 1 ground, 2 tree, 3 ball (unclashing: kept, so "ball" has two ids).
  const std::string a = oldFile(dir + "/a.exr", {{1, "ball"}, {2, "ground"}}, {1, 2});
  const std::string b = oldFile(dir + "/b.exr", {{1, "ground"}, {2, "tree"}, {3, "ball"}}, {1, 2, 3, 4});
  const std::string out = dir + "/out.exr";
  const auto r = deepref::testing::runDeeprefSplit("merge '" + a + "' '" + b + "' --remap-ids -o '" + out + "'");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  // b's 1 "ground" -> 2 (ground's id in a); b's 2 "tree" -> 5 (1..4 are used by a file).
  EXPECT_NE(r.err.find("merge: --remap-ids: " + b + ": objectid 1 ('ground'; 1 is 'ball' in an earlier file) is now 2"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(b + ": objectid 2 ('tree'; 2 is 'ground' in an earlier file) is now 5"), std::string::npos)
      << r.err;
  const deep::DeepImage m = deep::exr::readDeep(out);
  EXPECT_EQ(m.idManifest().at("objectid"), (Table{{1, "ball"}, {2, "ground"}, {3, "ball"}, {5, "tree"}}));
  EXPECT_EQ(m.idManifest().hashScheme("objectid"), "none");
  // Pixel x: a's sample (z = 1 + x) then b's (z = 1 + x); b's unnamed 4 stays 4.
  EXPECT_EQ(pixelIds(m), (std::vector<uint32_t>{1, 2, 2, 5, 3, 4}));
  const auto h = runDeepref("holdout '" + a + "' --by '" + b + "' --remap-ids -o '" + dir + "/h.exr'");
  ASSERT_EQ(h.exitCode, 0) << h.output;
  EXPECT_NE(h.output.find("holdout: --remap-ids: " + b + ": objectid 2 ('tree'"), std::string::npos) << h.output;
  EXPECT_EQ(deep::exr::readDeep(dir + "/h.exr").idManifest().at("objectid"), m.idManifest().at("objectid"));
}

TEST(MergeIds, OldAndNewFilesMerge) {
  const std::string dir = scratchDir("old_new");
  const std::string fresh = render(dir, "abut_a");
  const std::string old = oldFile(dir + "/old.exr", {{1, "nearLeft"}, {2, "ball"}}, {1, 2});
  const auto r = runDeepref("merge '" + fresh + "' '" + old + "' -o '" + dir + "/m.exr'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const deep::DeepImage m = deep::exr::readDeep(dir + "/m.exr");
  EXPECT_EQ(m.idManifest().at("objectid"),
            (Table{{1, "nearLeft"}, {2, "ball"}, {kHash.at("nearLeft"), "nearLeft"}}));
  EXPECT_EQ(m.idManifest().hashScheme("objectid"), "none");  // not every id is its name's hash any more
  // Two new renders of the same object merge without a clash and keep the scheme; so does --tidy.
  const auto t = runDeepref("merge '" + fresh + "' '" + fresh + "' --tidy -o '" + dir + "/t.exr'");
  ASSERT_EQ(t.exitCode, 0) << t.output;
  expectHashedManifest(deep::exr::readDeep(dir + "/t.exr"), {{kHash.at("nearLeft"), "nearLeft"}});
}

TEST(MergeIds, LibraryListsRemapsAndKeepsThemThroughTidy) {
  deep::DeepImage a(deep::Box2i::fromSize(1, 1), deep::Box2i::fromSize(1, 1), deep::ChannelLayout{{}, {"objectid"}});
  a.setSampleCounts({1});
  a.pixel(0).samples[0].a = 1.0f;
  a.pixel(0).ids[0] = 7;
  a.idManifest()["objectid"] = {{7, "x"}};
  deep::DeepImage b = a;
  b.idManifest()["objectid"] = {{7, "y"}};
  EXPECT_THROW(deep::mergeImages({&a, &b}), Error);
  deep::MergeOptions o;
  o.remapIds = o.tidy = true;
  deep::MergeStats stats;
  const deep::DeepImage m = deep::mergeImages({&a, &b}, o, {"a", "b"}, &stats);
  ASSERT_EQ(stats.remappedIds.size(), 1u);
  EXPECT_EQ(stats.remappedIds[0].input, 1u);
  EXPECT_EQ(stats.remappedIds[0].from, 7u);
  EXPECT_EQ(stats.remappedIds[0].to, 8u);
  EXPECT_EQ(stats.remappedIds[0].name, "y");
  EXPECT_EQ(stats.remappedIds[0].clashWith, "x");
  EXPECT_EQ(m.idManifest().at("objectid"), (Table{{7, "x"}, {8, "y"}}));
}

}  // namespace
}  // namespace deepref
