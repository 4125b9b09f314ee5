// HDF5 field files: round trip of data and attributes, atomic write (no temporary left), XDMF.
#include "periscale/randomfields/hdf5_io.h"

#include <gtest/gtest.h>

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
  EXPECT_NE(s.find("2DCoRectMesh"), std::string::npos);
  EXPECT_NE(s.find("f.h5:/realizations"), std::string::npos);
}

TEST(FieldIo, UncommittedFileLeavesNothing) {
  const auto dir = std::filesystem::temp_directory_path() / "periscale_test_io";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "never.h5").string();
  std::filesystem::remove(path);
  {
    auto f = h5::File::create(path);
    f.write("/x", std::vector<double>{1., 2.});
    // destroyed without commit(), as when a run throws half way
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}
