#include "core/demo_file.h"

#include <hdf5.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/fatal_signal.h"
#include "core/json_text.h"

namespace itorl::core {
namespace {

// Owns one HDF5 identifier and closes it with the matching H5?close.
class Handle {
 public:
  Handle(hid_t id, herr_t (*closer)(hid_t)) : id_(id), close_(closer) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(Handle&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = -1; }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle& operator=(Handle&&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }
  /// Closes now and reports the status (a file's close writes its metadata and can fail).
  herr_t close() {
    const herr_t status = id_ >= 0 ? close_(id_) : 0;
    id_ = -1;
    return status;
  }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints a stack trace on every failed call unless told not to; we report our own errors.
void silence_hdf5() {
  static const bool done = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)done;
}

// ---------------------------------------------------------------- writing

struct Writer {
  std::string path;  // the user's path, for messages

  void check(herr_t status, const std::string& field) const {
    if (status < 0) throw Error(path, field, "HDF5 write failed");
  }

  void attr_string(hid_t obj, const char* name, const std::string& value,
                   const std::string& where) {
    Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
    H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) throw Error(path, where + name, "cannot create attribute");
    std::string padded = value.empty() ? std::string(1, '\0') : value;
    check(H5Awrite(attr.get(), type.get(), padded.data()), where + name);
  }

  template <class T>
  void attr_array(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const T* data,
                  size_t n, const std::string& where) {
    const hsize_t dims[1] = {static_cast<hsize_t>(n)};
    Handle space(n == 0 ? H5Screate(H5S_NULL) : H5Screate_simple(1, dims, nullptr), H5Sclose);
    Handle attr(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) throw Error(path, where + name, "cannot create attribute");
    if (n > 0) check(H5Awrite(attr.get(), mem_type, data), where + name);
  }

  template <class T>
  void attr_scalar(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, T value,
                   const std::string& where) {
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) throw Error(path, where + name, "cannot create attribute");
    check(H5Awrite(attr.get(), mem_type, &value), where + name);
  }

  void dataset(hid_t group, const char* name, hid_t file_type, hid_t mem_type, const void* data,
               hsize_t rows, hsize_t cols, int rank, const std::string& where) {
    const hsize_t dims[2] = {rows, cols};
    Handle space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
    Handle set(
        H5Dcreate2(group, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
        H5Dclose);
    if (!set.ok()) throw Error(path, where + name, "cannot create dataset");
    if (rows * (rank == 2 ? cols : 1) > 0)
      check(H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where + name);
  }
};

std::string join(const std::vector<std::string>& parts) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) out += (i ? "," : "") + parts[i];
  return out;
}

// ---------------------------------------------------------------- reading

// What a crash inside libhdf5 while reading means (found by fuzz_demo_file: a damaged file that
// passes every check here and still makes H5Dread fault; tests/fuzz/third_party/).
constexpr const char* kCrashedReading =
    "libhdf5 crashed reading this: the file is damaged (regenerate it with itorl demos)";

struct Reader {
  std::string path;
  double file_bytes = 0;  // the file's size: what it can hold

  [[noreturn]] void fail(const std::string& field, const std::string& message) const {
    throw Error(path, field, message);
  }

  // Data a file declares beyond what it can hold is damage, refused before anything is
  // allocated for it (found by fuzz_demo_file: a damaged shape made the reader allocate 3 GB
  // and spend 13 s failing). Compressed (chunked) data may expand, up to 1024 times.
  void check_declared(const std::string& field, double bytes, bool compressed) const {
    const double limit = compressed ? 1024 * file_bytes : file_bytes;
    if (bytes > limit)
      fail(field, "declares " + format_number(bytes) + " bytes of data, more than the file (" +
                      format_number(file_bytes) + " bytes) can hold: a damaged file");
  }

  Handle open_attr(hid_t obj, const char* name, const std::string& where) const {
    const FatalContext crash(path, where + name, kCrashedReading);
    if (H5Aexists(obj, name) <= 0) fail(where + name, "missing attribute");
    Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) fail(where + name, "cannot open attribute");
    return attr;
  }

  std::string attr_string(hid_t obj, const char* name, const std::string& where) const {
    const FatalContext crash(path, where + name, kCrashedReading);
    Handle attr = open_attr(obj, name, where);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING) fail(where + name, "expected a string attribute");
    {
      Handle space(H5Aget_space(attr.get()), H5Sclose);
      if (H5Sget_simple_extent_npoints(space.get()) != 1)
        fail(where + name, "expected one string, got an array");
    }
    if (H5Tis_variable_str(type.get()) > 0) {
      Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(mem.get(), H5T_VARIABLE);
      char* value = nullptr;
      if (H5Aread(attr.get(), mem.get(), &value) < 0) fail(where + name, "cannot read attribute");
      std::string out = value ? value : "";
      H5free_memory(value);
      return out;
    }
    const size_t size = H5Tget_size(type.get());
    check_declared(where + name, static_cast<double>(size), false);
    std::string buffer(size + 1, '\0');
    Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), size + 1);
    if (H5Aread(attr.get(), mem.get(), buffer.data()) < 0)
      fail(where + name, "cannot read attribute");
    return std::string(buffer.c_str());
  }

  // A numeric attribute of any numeric class, read as `mem_type` (HDF5 converts).
  template <class T>
  std::vector<T> attr_numbers(hid_t obj, const char* name, hid_t mem_type,
                              const std::string& where) const {
    const FatalContext crash(path, where + name, kCrashedReading);
    Handle attr = open_attr(obj, name, where);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != H5T_INTEGER && cls != H5T_FLOAT) fail(where + name, "expected a numeric attribute");
    Handle space(H5Aget_space(attr.get()), H5Sclose);
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    if (H5Sget_simple_extent_type(space.get()) == H5S_NULL || n <= 0) return {};
    check_declared(where + name,
                   static_cast<double>(n) * static_cast<double>(H5Tget_size(type.get())), false);
    std::vector<T> out(static_cast<size_t>(n));
    if (H5Aread(attr.get(), mem_type, out.data()) < 0) fail(where + name, "cannot read attribute");
    return out;
  }

  // An integer attribute holding one value.
  template <class T>
  T attr_scalar(hid_t obj, const char* name, hid_t mem_type, const std::string& where) const {
    {
      const FatalContext crash(path, where + name, kCrashedReading);
      Handle attr = open_attr(obj, name, where);
      Handle type(H5Aget_type(attr.get()), H5Tclose);
      if (H5Tget_class(type.get()) != H5T_INTEGER)
        fail(where + name, "expected an integer attribute");
    }
    const auto values = attr_numbers<T>(obj, name, mem_type, where);
    if (values.size() != 1)
      fail(where + name, "expected one value, got " + std::to_string(values.size()));
    return values[0];
  }

  // Opens a dataset and checks its class and rank; returns its dimensions.
  std::vector<hsize_t> shape(hid_t set, H5T_class_t expected_class, int rank,
                             const std::string& field) const {
    Handle type(H5Dget_type(set), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != expected_class && !(expected_class == H5T_INTEGER && cls == H5T_ENUM))
      fail(field, std::string("expected ") +
                      (expected_class == H5T_FLOAT ? "floating-point" : "integer") + " data");
    Handle space(H5Dget_space(set), H5Sclose);
    const int actual_rank = H5Sget_simple_extent_ndims(space.get());
    if (actual_rank != rank)
      fail(field,
           "expected " + std::to_string(rank) + " dimensions, got " + std::to_string(actual_rank));
    std::vector<hsize_t> dims(static_cast<size_t>(rank));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    // A demo is small; a declared shape beyond this is damage, not data (and would not fit).
    const hsize_t limit = hsize_t{1} << 31;
    hsize_t elements = 1;
    for (hsize_t d : dims) {
      if (d > limit || (elements *= d) > limit) fail(field, "implausibly large shape");
    }
    Handle plist(H5Dget_create_plist(set), H5Pclose);
    check_declared(field,
                   static_cast<double>(elements) * static_cast<double>(H5Tget_size(type.get())),
                   H5Pget_layout(plist.get()) == H5D_CHUNKED);
    return dims;
  }

  // The group `name` of `parent`, `field` naming it in errors (`missing` if it is absent).
  Handle open_group(hid_t parent, const std::string& name, const std::string& field,
                    const char* missing) const {
    const FatalContext crash(path, field, kCrashedReading);
    if (H5Lexists(parent, name.c_str(), H5P_DEFAULT) <= 0) fail(field, missing);
    Handle group(H5Gopen2(parent, name.c_str(), H5P_DEFAULT), H5Gclose);
    if (!group.ok()) fail(field, "not a group");
    return group;
  }

  // Whether `parent` has a link `name`.
  bool has(hid_t parent, const char* name, const std::string& field) const {
    const FatalContext crash(path, field, kCrashedReading);
    return H5Lexists(parent, name, H5P_DEFAULT) > 0;
  }

  Handle open_dataset(hid_t group, const std::string& name, const std::string& field) const {
    if (H5Lexists(group, name.c_str(), H5P_DEFAULT) <= 0) fail(field, "missing dataset");
    Handle set(H5Dopen2(group, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!set.ok()) fail(field, "not a dataset");
    return set;
  }

  template <class M = MatrixRF>
  M matrix(hid_t group, const std::string& name, const std::string& field,
           hid_t mem_type = H5T_NATIVE_FLOAT) const {
    const FatalContext crash(path, field, kCrashedReading);
    Handle set = open_dataset(group, name, field);
    const auto dims = shape(set.get(), H5T_FLOAT, 2, field);
    M m(static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]));
    if (m.size() > 0 && H5Dread(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, m.data()) < 0)
      fail(field, "cannot read data (truncated file?)");
    return m;
  }

  template <class T>
  std::vector<T> vector(hid_t group, const std::string& name, H5T_class_t cls, hid_t mem_type,
                        const std::string& field) const {
    const FatalContext crash(path, field, kCrashedReading);
    Handle set = open_dataset(group, name, field);
    const auto dims = shape(set.get(), cls, 1, field);
    std::vector<T> v(static_cast<size_t>(dims[0]));
    if (!v.empty() && H5Dread(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      fail(field, "cannot read data (truncated file?)");
    return v;
  }
};

}  // namespace

void write_demo_file(const std::string& path, const DemoSet& demos) {
  silence_hdf5();
  demos.validate(path);
  AtomicFile out(path);
  Writer w{path};
  // The file is made in memory (HDF5's core driver, no backing store) and written by AtomicFile:
  // a full disk is then our write's error, naming the file and the cause. Written by libhdf5
  // itself, a failed flush left a file it could not close, and its exit handler
  // (H5_term_library) crashed on it with SIGSEGV.
  std::string image;
  {
    Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    if (!access.ok() || H5Pset_fapl_core(access.get(), size_t{1} << 20, 0) < 0)
      throw Error(path, "", "cannot set up an HDF5 file in memory");
    Handle file(H5Fcreate(out.temp_path().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()),
                H5Fclose);
    if (!file.ok()) throw Error(path, "", "cannot create an HDF5 file in memory");
    const hid_t root = file.get();
    const DemoSetSpec& s = demos.spec;
    w.attr_scalar<int>(root, "itorl_format", H5T_STD_I32LE, H5T_NATIVE_INT, kDemoFileFormat, "");
    w.attr_string(root, "suite", s.suite, "");
    w.attr_string(root, "env_options", s.env_options.dump(), "");
    w.attr_scalar<int>(root, "observation_dim", H5T_STD_I32LE, H5T_NATIVE_INT, s.observation_dim,
                       "");
    w.attr_scalar<int>(root, "action_dim", H5T_STD_I32LE, H5T_NATIVE_INT, s.action_dim, "");
    w.attr_scalar<int>(root, "feature_dim", H5T_STD_I32LE, H5T_NATIVE_INT, s.feature_dim, "");
    w.attr_scalar<int>(root, "task_param_dim", H5T_STD_I32LE, H5T_NATIVE_INT, s.task_param_dim, "");
    w.attr_string(root, "feature_names", join(s.feature_names), "");
    if (!s.provenance.is_object())
      throw Error(path, "provenance", "expected a JSON object, got " + s.provenance.dump());
    if (!s.provenance.empty()) w.attr_string(root, "provenance", s.provenance.dump(), "");
    int64_t steps = 0;
    for (const auto& d : demos.demos) steps += d.length();
    w.attr_scalar<int64_t>(root, "total_episodes", H5T_STD_I64LE, H5T_NATIVE_INT64,
                           static_cast<int64_t>(demos.demos.size()), "");
    w.attr_scalar<int64_t>(root, "total_steps", H5T_STD_I64LE, H5T_NATIVE_INT64, steps, "");

    for (size_t i = 0; i < demos.demos.size(); ++i) {
      const Demo& d = demos.demos[i];
      const std::string name = "episode_" + std::to_string(i);
      const std::string where = name + "/";
      Handle group(H5Gcreate2(root, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
      if (!group.ok()) throw Error(path, name, "cannot create group");
      const hid_t g = group.get();
      w.attr_scalar<int>(g, "id", H5T_STD_I32LE, H5T_NATIVE_INT, static_cast<int>(i), where);
      w.attr_string(g, "split", d.task.split, where);
      w.attr_scalar<int>(g, "map_id", H5T_STD_I32LE, H5T_NATIVE_INT, d.task.map_id, where);
      w.attr_scalar<uint64_t>(g, "map_seed", H5T_STD_U64LE, H5T_NATIVE_UINT64, d.task.map_seed,
                              where);
      w.attr_array(g, "start", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, d.task.start.data(),
                   d.task.start.size(), where);
      w.attr_array(g, "goal", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, d.task.goal.data(),
                   d.task.goal.size(), where);
      w.attr_array(g, "task_param", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, d.task.task_param.data(),
                   d.task.task_param.size(), where);
      const auto T = static_cast<hsize_t>(d.length());
      w.dataset(g, "observations", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, d.observations.data(), T + 1,
                static_cast<hsize_t>(d.observations.cols()), 2, where);
      w.dataset(g, "actions", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, d.actions.data(), T,
                static_cast<hsize_t>(d.actions.cols()), 2, where);
      w.dataset(g, "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, d.rewards.data(), T, 1, 1, where);
      w.dataset(g, "terminations", H5T_STD_U8LE, H5T_NATIVE_UINT8, d.terminations.data(), T, 1, 1,
                where);
      w.dataset(g, "truncations", H5T_STD_U8LE, H5T_NATIVE_UINT8, d.truncations.data(), T, 1, 1,
                where);
      Handle infos(H5Gcreate2(g, "infos", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
      if (!infos.ok()) throw Error(path, where + "infos", "cannot create group");
      w.dataset(infos.get(), "features", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, d.features.data(), T + 1,
                static_cast<hsize_t>(d.features.cols()), 2, where + "infos/");
      if (d.env_states.size() > 0)
        w.dataset(infos.get(), "env_states", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, d.env_states.data(),
                  T + 1, static_cast<hsize_t>(d.env_states.cols()), 2, where + "infos/");
    }
    if (H5Fflush(root, H5F_SCOPE_GLOBAL) < 0) throw Error(path, "", "HDF5 flush failed");
    const ssize_t size = H5Fget_file_image(root, nullptr, 0);
    if (size <= 0) throw Error(path, "", "cannot take the HDF5 file's image");
    image.resize(static_cast<size_t>(size));
    if (H5Fget_file_image(root, image.data(), image.size()) != size)
      throw Error(path, "", "cannot take the HDF5 file's image");
    if (file.close() < 0) throw Error(path, "", "cannot close the HDF5 file in memory");
  }
  out.write(image);
  out.commit();
}

DemoSet read_demo_file(const std::string& path) {
  silence_hdf5();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path, "", "no such file");
  Handle file = [&] {
    const FatalContext crash(path, "", kCrashedReading);
    if (H5Fis_hdf5(path.c_str()) <= 0)
      throw Error(path, "", "not an HDF5 file (or a truncated one)");
    return Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  }();
  if (!file.ok()) throw Error(path, "", "cannot open as HDF5 (truncated or damaged file?)");
  Reader r{path, static_cast<double>(std::filesystem::file_size(path, ec))};
  const hid_t root = file.get();

  const int format = r.attr_scalar<int>(root, "itorl_format", H5T_NATIVE_INT, "");
  if (format != kDemoFileFormat)
    r.fail("itorl_format", "unsupported format version " + std::to_string(format) + " (expected " +
                               std::to_string(kDemoFileFormat) + ")");
  DemoSet set;
  DemoSetSpec& s = set.spec;
  s.suite = r.attr_string(root, "suite", "");
  const std::string options = r.attr_string(root, "env_options", "");
  try {
    s.env_options = parse_json(options, "", "env_options");
  } catch (const Error& e) {
    r.fail("env_options", "not valid JSON: " + e.message());
  }
  s.observation_dim = r.attr_scalar<int>(root, "observation_dim", H5T_NATIVE_INT, "");
  s.action_dim = r.attr_scalar<int>(root, "action_dim", H5T_NATIVE_INT, "");
  s.feature_dim = r.attr_scalar<int>(root, "feature_dim", H5T_NATIVE_INT, "");
  s.task_param_dim = r.attr_scalar<int>(root, "task_param_dim", H5T_NATIVE_INT, "");
  {
    std::stringstream names(r.attr_string(root, "feature_names", ""));
    std::string name;
    while (std::getline(names, name, ',')) s.feature_names.push_back(name);
  }
  if (H5Aexists(root, "provenance") > 0) {  // optional: files before it, or made elsewhere
    try {
      s.provenance = parse_json(r.attr_string(root, "provenance", ""), "", "provenance");
    } catch (const Error& e) {
      r.fail("provenance", "not valid JSON: " + e.message());
    }
    if (!s.provenance.is_object()) r.fail("provenance", "expected a JSON object");
  }
  const int64_t episodes = r.attr_scalar<int64_t>(root, "total_episodes", H5T_NATIVE_INT64, "");
  const int64_t total_steps = r.attr_scalar<int64_t>(root, "total_steps", H5T_NATIVE_INT64, "");
  int64_t steps = 0;
  if (episodes < 0) r.fail("total_episodes", "negative");

  H5G_info_t info;
  {
    const FatalContext crash(path, "", kCrashedReading);
    if (H5Gget_info(root, &info) < 0) r.fail("", "cannot list groups");
  }
  if (static_cast<int64_t>(info.nlinks) != episodes)
    r.fail("total_episodes", "says " + std::to_string(episodes) + " episodes, the file has " +
                                 std::to_string(info.nlinks) + " groups");

  set.demos.resize(static_cast<size_t>(episodes));
  for (int64_t i = 0; i < episodes; ++i) {
    const std::string name = "episode_" + std::to_string(i);
    const std::string where = name + "/";
    const Handle group = r.open_group(root, name, name, "missing episode group");
    const hid_t g = group.get();
    Demo& d = set.demos[static_cast<size_t>(i)];
    d.task.split = r.attr_string(g, "split", where);
    d.task.map_id = r.attr_scalar<int>(g, "map_id", H5T_NATIVE_INT, where);
    d.task.map_seed = r.attr_scalar<uint64_t>(g, "map_seed", H5T_NATIVE_UINT64, where);
    d.task.start = r.attr_numbers<double>(g, "start", H5T_NATIVE_DOUBLE, where);
    d.task.goal = r.attr_numbers<double>(g, "goal", H5T_NATIVE_DOUBLE, where);
    d.task.task_param = r.attr_numbers<float>(g, "task_param", H5T_NATIVE_FLOAT, where);
    d.observations = r.matrix(g, "observations", where + "observations");
    d.actions = r.matrix(g, "actions", where + "actions");
    d.rewards = r.vector<double>(g, "rewards", H5T_FLOAT, H5T_NATIVE_DOUBLE, where + "rewards");
    d.terminations =
        r.vector<uint8_t>(g, "terminations", H5T_INTEGER, H5T_NATIVE_UINT8, where + "terminations");
    d.truncations =
        r.vector<uint8_t>(g, "truncations", H5T_INTEGER, H5T_NATIVE_UINT8, where + "truncations");
    const Handle infos = r.open_group(g, "infos", where + "infos", "missing group");
    d.features = r.matrix(infos.get(), "features", where + "infos/features");
    if (r.has(infos.get(), "env_states", where + "infos/env_states"))  // optional
      d.env_states = r.matrix<MatrixRD>(infos.get(), "env_states", where + "infos/env_states",
                                        H5T_NATIVE_DOUBLE);
    steps += d.actions.rows();
  }
  if (steps != total_steps)
    r.fail("total_steps",
           "says " + std::to_string(total_steps) + ", the episodes hold " + std::to_string(steps));
  set.validate(path);
  return set;
}

namespace {

// FNV-1a, 64 bits, over raw bytes: enough to tell two demo sets apart, not a cryptographic hash.
class Fnv1a {
 public:
  void bytes(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 0x100000001b3ULL;
  }
  template <typename T>
  void value(const T& v) {
    bytes(&v, sizeof v);
  }
  void text(const std::string& s) {
    value(static_cast<uint64_t>(s.size()));
    bytes(s.data(), s.size());
  }
  template <typename T>
  void vector(const std::vector<T>& v) {
    value(static_cast<uint64_t>(v.size()));
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
  template <typename M>
  void matrix(const M& m) {
    value(static_cast<int64_t>(m.rows()));
    value(static_cast<int64_t>(m.cols()));
    if (m.size() > 0) bytes(m.data(), static_cast<size_t>(m.size()) * sizeof(typename M::Scalar));
  }
  uint64_t get() const { return h_; }

 private:
  uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace

std::string demo_digest(const DemoSet& demos) {
  Fnv1a h;
  h.text(demos.spec.suite);
  h.value(static_cast<uint64_t>(demos.demos.size()));
  for (const Demo& d : demos.demos) {
    h.text(d.task.split);
    h.value(static_cast<int64_t>(d.task.map_id));
    h.value(d.task.map_seed);
    h.vector(d.task.start);
    h.vector(d.task.goal);
    h.vector(d.task.task_param);
    h.matrix(d.observations);
    h.matrix(d.actions);
    h.matrix(d.features);
    h.vector(d.rewards);
    h.vector(d.terminations);
    h.vector(d.truncations);
    h.matrix(d.env_states);
  }
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h.get()));
  return out;
}

}  // namespace itorl::core
