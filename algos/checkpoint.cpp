#include "algos/checkpoint.h"

#include <ATen/CPUGeneratorImpl.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <thread>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/failpoint.h"

namespace itorl::algos {

void load_checked(torch::serialize::InputArchive& archive, torch::nn::Module& module,
                  const std::string& where) {
  std::vector<std::pair<std::string, std::vector<int64_t>>> shapes;
  for (const auto& p : module.named_parameters(true))
    shapes.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : module.named_buffers(true))
    shapes.emplace_back(b.key(), b.value().sizes().vec());
  module.load(archive);
  auto now = module.named_parameters(true);
  auto buffers = module.named_buffers(true);
  for (const auto& [key, shape] : shapes) {
    const torch::Tensor* t = now.find(key);
    if (!t) t = buffers.find(key);
    if (t && t->sizes().vec() != shape)
      throw core::Error("", where + "/" + key,
                        "has shape " + c10::str(t->sizes()) +
                            " in the checkpoint, this configuration builds " +
                            c10::str(c10::IntArrayRef(shape)) + " (another architecture or size)");
  }
}

torch::Tensor rng_tensor(const core::Rng& rng) {
  const auto st = rng.state();
  std::vector<int64_t> v(st.begin(), st.end());
  return torch::tensor(v, torch::kLong);
}

core::Rng rng_from(const torch::Tensor& t) {
  core::Rng r;
  core::Rng::State st{};
  if (t.numel() != static_cast<int64_t>(st.size()))
    throw core::Error("", "rng", "expected " + std::to_string(st.size()) + " state words");
  for (size_t i = 0; i < st.size(); ++i)
    st[i] = static_cast<uint64_t>(t[static_cast<int64_t>(i)].item<int64_t>());
  r.set_state(st);
  return r;
}

torch::Tensor generator_state() { return at::detail::getDefaultCPUGenerator().get_state(); }

void set_generator_state(const torch::Tensor& s) {
  at::Generator generator = at::detail::getDefaultCPUGenerator();  // a handle to the global one
  generator.set_state(s);
}

namespace {

// The file: a 24-byte header, then torch's archive (a zip) as the payload.
//   0  "ITORLCK1"                 8 bytes
//   8  payload size               uint64, little-endian
//  16  payload CRC-32 (zlib's)    uint32, little-endian
//  20  0                          4 bytes, reserved
// A file that starts "PK" is a bare archive (itorl < 0.4), read unchecked.
constexpr char kMagic[8] = {'I', 'T', 'O', 'R', 'L', 'C', 'K', '1'};
constexpr size_t kHeader = 24;

void put_le(char* out, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
uint64_t get_le(const char* in, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i)
    v |= static_cast<uint64_t>(static_cast<unsigned char>(in[i])) << (8 * i);
  return v;
}

uint32_t crc32_of(const char* data, size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (size > 0) {  // zlib takes a uInt length
    const auto n = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(data), n);
    data += n;
    size -= n;
  }
  return static_cast<uint32_t>(crc);
}

}  // namespace

void save_archive(const std::string& path,
                  const std::function<void(torch::serialize::OutputArchive&)>& write) {
  const auto folder = std::filesystem::path(path).parent_path();
  if (!folder.empty()) std::filesystem::create_directories(folder);
  core::AtomicFile out(path);
  torch::serialize::OutputArchive archive;
  write(archive);
  // Serialised to memory first: torch's file writer cannot report a failed write without
  // aborting (it throws from a destructor), and the checksum needs the bytes anyway.
  std::string payload;
  archive.save_to([&payload](const void* data, size_t size) {
    payload.append(static_cast<const char*>(data), size);
    return size;
  });
  char header[kHeader] = {};
  std::memcpy(header, kMagic, sizeof kMagic);
  put_le(header + 8, payload.size(), 8);
  put_le(header + 16, crc32_of(payload.data(), payload.size()), 4);
  out.write(header, kHeader);
  if (core::failpoint("checkpoint.slow_write"))  // a slower machine's disk
    std::this_thread::sleep_for(std::chrono::seconds(4));
  if (core::failpoint("checkpoint.kill_mid_write")) {  // a crash halfway through the file
    out.write(payload.data(), payload.size() / 2);
    std::raise(SIGKILL);
  }
  out.write(payload);
  out.commit();
}

std::string read_checkpoint_payload(const std::string& path) {
  if (!std::filesystem::exists(path)) throw core::Error(path, "", "missing: no checkpoint");
  std::string bytes = core::read_file(path);
  if (bytes.size() >= 2 && bytes[0] == 'P' && bytes[1] == 'K') return bytes;  // itorl < 0.4
  if (bytes.size() < kHeader || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw core::Error(path, "", "not an itorl checkpoint (no ITORLCK1 header)");
  if (get_le(bytes.data() + 20, 4) != 0)
    throw core::Error(path, "", "corrupt: its header's reserved bytes are not zero");
  const uint64_t size = get_le(bytes.data() + 8, 8);
  if (size != bytes.size() - kHeader)
    throw core::Error(path, "",
                      "truncated or extended: the header promises " + std::to_string(size) +
                          " bytes of archive, the file holds " +
                          std::to_string(bytes.size() - kHeader));
  const auto want = static_cast<uint32_t>(get_le(bytes.data() + 16, 4));
  const uint32_t got = crc32_of(bytes.data() + kHeader, bytes.size() - kHeader);
  if (want != got)
    throw core::Error(path, "",
                      "corrupt: its checksum does not match its contents (a damaged disk or a "
                      "partial copy); use an older checkpoint or retrain");
  bytes.erase(0, kHeader);
  return bytes;
}

namespace {
// The first non-empty line of a message (torch's carry source excerpts and backtraces).
std::string first_line(const std::string& s) {
  size_t begin = s.find_first_not_of("\n ");
  if (begin == std::string::npos) return "(no message)";
  return s.substr(begin, s.find('\n', begin) - begin);
}
}  // namespace

void read_archive(const std::string& path, torch::serialize::InputArchive& archive,
                  std::string& payload) {
  payload = read_checkpoint_payload(path);
  archive.load_from(payload.data(), payload.size());
}

void load_archive(const std::string& path,
                  const std::function<void(torch::serialize::InputArchive&)>& read) {
  if (!std::filesystem::exists(path)) throw core::Error(path, "", "no checkpoint to resume from");
  try {
    torch::serialize::InputArchive archive;
    std::string payload;
    read_archive(path, archive, payload);
    read(archive);
  } catch (const core::Error& e) {
    throw core::Error(path, e.field(), e.message());
  } catch (const c10::Error& e) {
    throw core::Error(
        path, "",
        std::string("cannot resume (truncated, or made by another configuration?): ") +
            e.what_without_backtrace());
  } catch (const std::exception& e) {
    // torch's archive reader throws more than c10::Error on a damaged payload (the TorchScript
    // importer's torch::jit::ErrorReport, found by fuzz_checkpoint).
    throw core::Error(path, "", "not a readable torch archive (damaged?): " + first_line(e.what()));
  }
}

int64_t load_actor(const std::string& checkpoint, models::Actor& actor) {
  try {
    torch::serialize::InputArchive archive, sub;
    std::string payload;
    read_archive(checkpoint, archive, payload);
    archive.read("actor", sub);
    load_checked(sub, actor, "actor");
    torch::Tensor counters;
    if (archive.try_read("trainer/counters", counters) && counters.numel() > 0)
      return counters[0].item<int64_t>();
    return -1;
  } catch (const core::Error& e) {
    throw core::Error(checkpoint, e.field(), e.message());
  } catch (const c10::Error& e) {
    throw core::Error(checkpoint, "actor",
                      std::string("cannot load (truncated, or another architecture?): ") +
                          e.what_without_backtrace());
  } catch (const std::exception& e) {
    throw core::Error(checkpoint, "",
                      "not a readable torch archive (damaged?): " + first_line(e.what()));
  }
}

}  // namespace itorl::algos
