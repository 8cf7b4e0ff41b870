#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "tests/test_support.h"

using namespace itorl::core;
using itorl::testing::TempDir;

namespace {

DemoSet make_set() {
  DemoSet set;
  set.spec.suite = "maze/single/obs/coord";
  set.spec.env_options = {{"view_length", 5.0}};
  set.spec.observation_dim = 3;
  set.spec.action_dim = 2;
  set.spec.feature_dim = 2;
  set.spec.task_param_dim = 4;
  set.spec.feature_names = {"x", "y"};
  for (int i = 0; i < 3; ++i) {
    Demo d;
    const int T = 4 + i;
    d.task.split = i == 2 ? kSplitNewDemo : kSplitTrain;
    d.task.map_id = i;
    d.task.map_seed = 0xfedcba9876543210ULL + static_cast<uint64_t>(i);
    d.task.start = {0.0, 0.1 * i};
    d.task.goal = {3.25, -7.5};
    d.task.task_param = {0.1f, 0.2f, 1.0f, 0.0f};
    d.observations = MatrixRF::Random(T + 1, 3);
    d.actions = MatrixRF::Random(T, 2);
    d.features = MatrixRF::Random(T + 1, 2);
    d.rewards.assign(static_cast<size_t>(T), 0.0);
    d.rewards.back() = 1.0;
    d.terminations.assign(static_cast<size_t>(T), 0);
    d.terminations.back() = 1;
    d.truncations.assign(static_cast<size_t>(T), 0);
    set.demos.push_back(d);
  }
  return set;
}

std::string error_of(const std::string& path) {
  try {
    read_demo_file(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// Opens a written file to damage it.
struct Editor {
  explicit Editor(const std::string& path) {
    file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  }
  ~Editor() { H5Fclose(file); }
  void remove(const char* link) { H5Ldelete(file, link, H5P_DEFAULT); }
  void replace_float(const char* name, hsize_t rows, hsize_t cols, float value) {
    remove(name);
    const hsize_t dims[2] = {rows, cols};
    hid_t space = H5Screate_simple(2, dims, nullptr);
    hid_t set =
        H5Dcreate2(file, name, H5T_IEEE_F32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<float> data(rows * cols, value);
    H5Dwrite(set, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
    H5Dclose(set);
    H5Sclose(space);
  }
  void replace_int(const char* name, hsize_t rows, hsize_t cols) {
    remove(name);
    const hsize_t dims[2] = {rows, cols};
    hid_t space = H5Screate_simple(2, dims, nullptr);
    hid_t set = H5Dcreate2(file, name, H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<int> data(rows * cols, 1);
    H5Dwrite(set, H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
    H5Dclose(set);
    H5Sclose(space);
  }
  hid_t file;
};

void expect_contains(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "'" << part << "' not in: " << text;
}

}  // namespace

TEST(DemoFile, RoundTripIsExact) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  const DemoSet set = make_set();
  write_demo_file(path, set);
  const DemoSet back = read_demo_file(path);
  EXPECT_EQ(back.spec.suite, set.spec.suite);
  EXPECT_EQ(back.spec.env_options, set.spec.env_options);
  EXPECT_EQ(back.spec.feature_names, set.spec.feature_names);
  EXPECT_EQ(back.spec.task_param_dim, 4);
  ASSERT_EQ(back.demos.size(), set.demos.size());
  for (size_t i = 0; i < set.demos.size(); ++i) {
    const Demo &a = set.demos[i], &b = back.demos[i];
    EXPECT_EQ(a.observations, b.observations);
    EXPECT_EQ(a.actions, b.actions);
    EXPECT_EQ(a.features, b.features);
    EXPECT_EQ(a.rewards, b.rewards);
    EXPECT_EQ(a.terminations, b.terminations);
    EXPECT_EQ(a.truncations, b.truncations);
    EXPECT_EQ(a.task.split, b.task.split);
    EXPECT_EQ(a.task.map_id, b.task.map_id);
    EXPECT_EQ(a.task.map_seed, b.task.map_seed);
    EXPECT_EQ(a.task.start, b.task.start);
    EXPECT_EQ(a.task.goal, b.task.goal);
    EXPECT_EQ(a.task.task_param, b.task.task_param);
  }
  EXPECT_EQ(back.indices(kSplitNewDemo), std::vector<int>{2});
  EXPECT_EQ(itorl::testing::count_files(dir.path()), 1);  // no temporary left behind
}

// A run's exported policy records its demos' digest, so that demos generated again for a run
// that kept no demos.h5 are checked against those it trained on.
TEST(DemoFile, TheDigestSurvivesTheFileAndChangesWithAnyNumberOrTask) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  const DemoSet set = make_set();
  write_demo_file(path, set);
  const std::string digest = demo_digest(set);
  EXPECT_EQ(digest.size(), 16u);
  EXPECT_EQ(demo_digest(read_demo_file(path)), digest);
  DemoSet changed = set;
  changed.demos[1].actions(2, 1) = std::nextafter(changed.demos[1].actions(2, 1), 2.0f);
  EXPECT_NE(demo_digest(changed), digest);  // one float, one ULP
  changed = set;
  changed.demos[0].task.map_seed += 1;
  EXPECT_NE(demo_digest(changed), digest);
  changed = set;
  changed.demos[2].task.split = kSplitNewMap;
  EXPECT_NE(demo_digest(changed), digest);
  changed = set;
  std::swap(changed.demos[0], changed.demos[1]);  // the order is part of the set
  EXPECT_NE(demo_digest(changed), digest);
  changed = set;
  changed.notes.push_back("experts: 100 % success");  // not written to files: not digested
  EXPECT_EQ(demo_digest(changed), digest);
}

TEST(DemoFile, NotHdf5IsRefused) {
  TempDir dir;
  write_file_atomic(dir.file("text.h5"), "hello, I am not HDF5\n");
  expect_contains(error_of(dir.file("text.h5")), "not an HDF5 file");
  expect_contains(error_of(dir.file("missing.h5")), "no such file");
}

TEST(DemoFile, TruncatedFileIsRefused) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  const std::string m = error_of(path);
  expect_contains(m, path);
  EXPECT_EQ(m.find("(no error)"), std::string::npos);
}

TEST(DemoFile, MissingDatasetNamesEpisodeAndField) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  Editor(path).remove("episode_1/actions");
  const std::string m = error_of(path);
  expect_contains(m, path);
  expect_contains(m, "episode_1/actions");
  expect_contains(m, "missing dataset");
}

TEST(DemoFile, WrongShapeIsRefused) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  Editor(path).replace_float("episode_0/actions", 4, 3, 0.5f);  // 3 columns, action_dim is 2
  const std::string m = error_of(path);
  expect_contains(m, "episode_0/actions");
  expect_contains(m, "expected shape (4, 2)");
}

TEST(DemoFile, ObservationRowsMustBeTPlusOne) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  Editor(path).replace_float("episode_0/observations", 4, 3, 0.5f);
  expect_contains(error_of(path), "episode_0/observations: expected shape (5, 3)");
}

TEST(DemoFile, NanIsRefusedWithItsPlace) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  Editor(path).replace_float("episode_2/observations", 7, 3, NAN);
  const std::string m = error_of(path);
  expect_contains(m, "episode_2/observations");
  expect_contains(m, "non-finite");
}

TEST(DemoFile, WrongDtypeIsRefused) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  Editor(path).replace_int("episode_0/observations", 5, 3);
  const std::string m = error_of(path);
  expect_contains(m, "episode_0/observations");
  expect_contains(m, "floating-point");
}

TEST(DemoFile, MissingAttributeAndEpisodeAreRefused) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  {
    Editor e(path);
    H5Adelete_by_name(e.file, "episode_1", "goal", H5P_DEFAULT);
  }
  expect_contains(error_of(path), "episode_1/goal: missing attribute");
  write_demo_file(path, make_set());
  Editor(path).remove("episode_2");
  expect_contains(error_of(path), "total_episodes");
}

TEST(DemoFile, NonScalarStringAttributeIsRefusedNotOverrun) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  {
    Editor e(path);
    H5Adelete(e.file, "suite");
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, 8);
    const hsize_t n = 4096;
    hid_t space = H5Screate_simple(1, &n, nullptr);
    hid_t attr = H5Acreate2(e.file, "suite", type, space, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<char> data(8 * n, 'a');
    H5Awrite(attr, type, data.data());
    H5Aclose(attr);
    H5Sclose(space);
    H5Tclose(type);
  }
  expect_contains(error_of(path), "suite: expected one string");
}

TEST(DemoFile, IntegerFieldsMustBeIntegersAndFlagsZeroOrOne) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  {
    Editor e(path);
    H5Adelete(e.file, "action_dim");
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t attr = H5Acreate2(e.file, "action_dim", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    const double v = 2.5;
    H5Awrite(attr, H5T_NATIVE_DOUBLE, &v);
    H5Aclose(attr);
    H5Sclose(space);
  }
  expect_contains(error_of(path), "action_dim: expected an integer attribute");

  write_demo_file(path, make_set());
  {
    Editor e(path);
    e.remove("episode_0/terminations");
    const hsize_t n = 4;
    hid_t space = H5Screate_simple(1, &n, nullptr);
    hid_t set = H5Dcreate2(e.file, "episode_0/terminations", H5T_STD_U8LE, space, H5P_DEFAULT,
                           H5P_DEFAULT, H5P_DEFAULT);
    const uint8_t flags[4] = {0, 0, 7, 1};
    H5Dwrite(set, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, flags);
    H5Dclose(set);
    H5Sclose(space);
  }
  expect_contains(error_of(path), "episode_0/terminations: expected 0 or 1");
}

TEST(DemoFile, TotalStepsMustMatch) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  {
    Editor e(path);
    hid_t attr = H5Aopen(e.file, "total_steps", H5P_DEFAULT);
    const int64_t v = 99;
    H5Awrite(attr, H5T_NATIVE_INT64, &v);
    H5Aclose(attr);
  }
  expect_contains(error_of(path), "total_steps");
}

TEST(DemoFile, FeatureNamesWithCommasAreRefused) {
  TempDir dir;
  DemoSet set = make_set();
  set.spec.feature_names = {"x,1", "y"};
  EXPECT_THROW(write_demo_file(dir.file("demos.h5"), set), Error);
}

TEST(DemoFile, InvalidSetIsNotWrittenAtAll) {
  TempDir dir;
  DemoSet set = make_set();
  set.demos[1].actions(0, 0) = INFINITY;
  EXPECT_THROW(write_demo_file(dir.file("demos.h5"), set), Error);
  set = make_set();
  set.demos[0].task.split = "validation";
  try {
    write_demo_file(dir.file("demos.h5"), set);
    FAIL() << "unknown split accepted";
  } catch (const Error& e) {
    expect_contains(e.what(), "episode_0/split");
  }
  EXPECT_EQ(itorl::testing::count_files(dir.path()), 0);
}

TEST(DemoFile, UnwritableFolderIsAnErrorNamingThePath) {
  try {
    write_demo_file("/nonexistent-folder/demos.h5", make_set());
    FAIL();
  } catch (const Error& e) {
    expect_contains(e.what(), "/nonexistent-folder/demos.h5");
    expect_contains(e.what(), "does not exist");
  }
}

TEST(DemoFile, FailedRewriteKeepsTheOldFile) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  write_demo_file(path, make_set());
  DemoSet bad = make_set();
  bad.demos[0].rewards.pop_back();
  EXPECT_THROW(write_demo_file(path, bad), Error);
  EXPECT_EQ(read_demo_file(path).demos.size(), 3u);
}

TEST(DemoFile, EnvStatesRoundTripExactlyAndAreOptional) {
  TempDir dir;
  DemoSet set = make_set();
  for (auto& d : set.demos) {
    d.env_states = MatrixRD::Random(d.length() + 1, 4);
    d.env_states(0, 0) = 0.1234567890123456789;  // double precision survives
  }
  const std::string path = dir.file("states.h5");
  write_demo_file(path, set);
  const DemoSet back = read_demo_file(path);
  for (size_t i = 0; i < set.demos.size(); ++i)
    EXPECT_EQ(back.demos[i].env_states, set.demos[i].env_states);
  // Without env states nothing is written and nothing comes back.
  write_demo_file(dir.file("plain.h5"), make_set());
  EXPECT_EQ(read_demo_file(dir.file("plain.h5")).demos[0].env_states.size(), 0);
}

TEST(DemoFile, EnvStatesOfAnotherWidthOrNotFiniteAreRefusedWithTheirPlace) {
  TempDir dir;
  DemoSet set = make_set();
  for (auto& d : set.demos) d.env_states = MatrixRD::Zero(d.length() + 1, 4);
  set.demos[1].env_states = MatrixRD::Zero(set.demos[1].length() + 1, 3);
  try {
    write_demo_file(dir.file("a.h5"), set);
    FAIL() << "another width was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("episode_1/infos/env_states"), std::string::npos)
        << e.what();
  }
  set.demos[1].env_states = MatrixRD::Zero(set.demos[1].length() + 1, 4);
  set.demos[2].env_states(2, 3) = NAN;
  try {
    write_demo_file(dir.file("b.h5"), set);
    FAIL() << "a NaN was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("episode_2/infos/env_states"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("row 2, column 3"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("a.h5")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("b.h5")));
}

// A set records how it was made (the seed and suite section): written, read back, optional (a
// file without it reads as {}), and refused with its field when it is not a JSON object.
TEST(DemoFile, ProvenanceRoundTripsIsOptionalAndMustBeAJsonObject) {
  TempDir dir;
  const std::string path = dir.file("demos.h5");
  DemoSet set = make_set();
  write_demo_file(path, set);
  EXPECT_TRUE(read_demo_file(path).spec.provenance.empty());  // none given: none written
  set.spec.provenance = {{"seed", 7}, {"suite", {{"preset", "small"}, {"maps", 12}}}};
  write_demo_file(path, set);
  EXPECT_EQ(read_demo_file(path).spec.provenance, set.spec.provenance);
  DemoSet plain = set;
  plain.spec.provenance = nlohmann::json::object();
  EXPECT_EQ(demo_digest(read_demo_file(path)), demo_digest(plain));  // not in the digest
  // The last: nested past what itorl reads (a copy recursed once per level; 30 000 levels keep
  // the attribute within HDF5's 64 kB for one in an object header).
  for (const std::string& text :
       {std::string("{not json"), std::string("[1, 2]"),
        "{\"a\":" + std::string(30000, '[') + std::string(30000, ']') + "}"}) {
    {
      Editor e(path);
      H5Adelete(e.file, "provenance");
      hid_t type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, text.size());
      hid_t space = H5Screate(H5S_SCALAR);
      hid_t attr = H5Acreate2(e.file, "provenance", type, space, H5P_DEFAULT, H5P_DEFAULT);
      H5Awrite(attr, type, text.data());
      H5Aclose(attr);
      H5Sclose(space);
      H5Tclose(type);
    }
    const std::string error = error_of(path);
    expect_contains(error, "provenance");
    expect_contains(error, text[0] == '{' ? "not valid JSON" : "expected a JSON object");
    if (text.size() > 1000) expect_contains(error, "nested deeper than 100 levels");
  }
}
