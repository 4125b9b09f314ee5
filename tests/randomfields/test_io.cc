// HDF5 field files: round trip of data and attributes, atomic write (no temporary left), XDMF.
#include "periscale/core/hdf5_io.h"
#include "periscale/core/xdmf.h"
#include "periscale/randomfields/field_io.h"

#include <gtest/gtest.h>

#include <cmath>

#include <filesystem>
#include <fstream>

using namespace periscale;
using namespace periscale::randomfields;

TEST(FieldIo, RoundTripWithAttributesAndAtomicRename) {
  const auto dir = std::filesystem::temp_directory_path() / "periscale_test_io";
  std::filesystem::create_directories(dir);
  const Lattice L = Lattice::make(2, {3, 4, 1}, {0.5, 0.5, 1});
  std::vector<std::vector<double>> r{std::vector<double>(12), std::vector<double>(12)};
  for (int i = 0; i < 12; ++i) r[0][i] = i, r[1][i] = -i * 0.5;
  FieldFileMetadata meta;
  meta.seed = 77;
  meta.text["model"] = "stable(scale_length=1, alpha=1)";
  meta.numbers["model_correlation_length_m"] = 0.25;
  const std::string path = (dir / "f.h5").string();
  write_fields_h5(path, L, r, meta);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  auto f = h5::File::open_read(path);
  std::vector<std::uint64_t> shape;
  const auto v = f.read_doubles("/realizations", &shape);
  ASSERT_EQ(shape, (std::vector<std::uint64_t>{2, 3, 4}));
  EXPECT_EQ(v[5], 5.);
  EXPECT_EQ(v[12 + 3], -1.5);
  EXPECT_EQ(f.string_attribute("/", "model"), meta.text["model"]);
  EXPECT_EQ(f.double_attribute("/", "model_correlation_length_m"), 0.25);
  write_fields_xdmf((dir / "f.xdmf").string(), "f.h5", L, 2);
  std::ifstream x(dir / "f.xdmf");
  std::string s((std::istreambuf_iterator<char>(x)), {});
  // ParaView reads whole datasets (no hyperslabs) on a structured grid with explicit node
  // coordinates: /realizations is a virtual view of /fields/r<k>, /lattice_xyz_m puts node
  // (i, j) at (i dx, j dy) whatever the storage order (paraview_check.py opens it in ParaView)
  EXPECT_NE(s.find("2DSMesh"), std::string::npos);
  EXPECT_NE(s.find("f.h5:/fields/r1"), std::string::npos);
  EXPECT_EQ(s.find("HyperSlab"), std::string::npos);
  EXPECT_EQ(f.read_doubles("/fields/r1"), r[1]);
  std::vector<std::uint64_t> xs;
  const auto xyz = f.read_doubles("/lattice_xyz_m", &xs);
  ASSERT_EQ(xs, (std::vector<std::uint64_t>{12, 3}));
  EXPECT_EQ(xyz[3 * 11], 1.0);     // node (2, 3): x = 2 * 0.5
  EXPECT_EQ(xyz[3 * 11 + 1], 1.5); //             y = 3 * 0.5
  EXPECT_EQ(xyz[3 * 11 + 2], 0.0);
}

TEST(Xdmf, RejectsAttributesThatDoNotMatchTheNodes) {
  namespace x = periscale::xdmf;
  x::Grid g{"g", {3, 4}, {"f.h5", "/xyz", {12, 3}}, {{"a", {"f.h5", "/a", {3, 4}}}}, 0.};
  EXPECT_NO_THROW(x::to_xml("n", {g}, x::Collection::temporal));
  g.attributes[0].data.dims = {3, 5};
  EXPECT_THROW(x::to_xml("n", {g}, x::Collection::temporal), std::invalid_argument);
  g.attributes[0].data.dims = {12};
  g.lattice_dims = {4, 4};
  EXPECT_THROW(x::to_xml("n", {g}, x::Collection::none), std::invalid_argument);
  g.lattice_dims = {3, 4};
  g.time = NAN;
  EXPECT_THROW(x::to_xml("n", {g}, x::Collection::temporal), std::invalid_argument);
}

TEST(FieldIo, UncommittedFileLeavesNothing) {
  const auto dir = std::filesystem::temp_directory_path() / "periscale_test_io";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "never.h5").string();
  std::filesystem::remove(path);
  {
    auto f = h5::File::create(path);
    f.write("/x", std::vector<double>{1., 2.}, {"m", "test values"});
    // destroyed without commit(), as when a run throws half way
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

// Every dataset says what it holds (issue 38): units and description are stored as attributes
// and an empty one is refused at write. (File::commit checks every dataset again before the
// file reaches the disk; check_outputs.py checks every file of every workflow.)
TEST(FieldIo, EveryDatasetCarriesUnitsAndDescription) {
  const auto dir = std::filesystem::temp_directory_path() / "periscale_test_io";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "described.h5").string();
  std::filesystem::remove(path);
  {
    auto f = h5::File::create(path);
    f.write("/group/speed", std::vector<double>{1., 2.}, {"m/s", "speed of two nodes"});
    const std::vector<std::uint8_t> flags{1, 0};
    f.write("/flags", {2}, flags.data(), {"1", "1 spall, 0 none"});
    EXPECT_THROW(f.write("/no_units", std::vector<double>{1.}, {"", "x"}), std::logic_error);
    EXPECT_THROW(f.write("/no_text", std::vector<double>{1.}, {"m", ""}), std::logic_error);
    EXPECT_EQ(f.datasets(), (std::vector<std::string>{"/flags", "/group/speed"}));
    f.commit();
  }
  auto f = h5::File::open_read(path);
  EXPECT_EQ(f.string_attribute("/group/speed", "units"), "m/s");
  EXPECT_EQ(f.string_attribute("/group/speed", "description"), "speed of two nodes");
  EXPECT_EQ(f.string_attribute("/flags", "units"), "1");
  EXPECT_EQ(f.read_bytes("/flags"), (std::vector<std::uint8_t>{1, 0}));

  // the field writer describes its realizations in the units it is given
  const Lattice L = Lattice::make(2, {3, 2, 1}, {0.5, 0.5, 1});
  FieldFileMetadata meta;
  meta.field_units = "Pa";
  const std::string fp = (dir / "fields_described.h5").string();
  write_fields_h5(fp, L, {std::vector<double>(6, 1.)}, meta);
  auto g = h5::File::open_read(fp);
  for (const auto& d : g.datasets()) {
    EXPECT_TRUE(g.has_attribute(d, "units")) << d;
    EXPECT_TRUE(g.has_attribute(d, "description")) << d;
  }
  EXPECT_EQ(g.string_attribute("/fields/r0", "units"), "Pa");
  EXPECT_EQ(g.string_attribute("/realizations", "units"), "Pa");
  EXPECT_EQ(g.string_attribute("/lattice_xyz_m", "units"), "m");
}
