#include "core/tfevents.h"

#include <fcntl.h>
#include <isa-l/crc.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/write_all.h"

namespace itorl::core {
namespace fs = std::filesystem;

uint32_t crc32c(const void* data, size_t size) {
  // ISA-L's crc32_iscsi takes the register as it is: the standard CRC-32C starts from all ones
  // and inverts the result. Its length is an int: long inputs go in pieces.
  uint32_t crc = 0xffffffffu;
  const auto* p = static_cast<const unsigned char*>(data);
  while (size > 0) {
    const size_t n = std::min<size_t>(size, 1u << 30);
    crc = crc32_iscsi(const_cast<unsigned char*>(p), static_cast<int>(n), crc);
    p += n;
    size -= n;
  }
  return ~crc;
}

uint32_t masked_crc32c(const void* data, size_t size) {
  const uint32_t crc = crc32c(data, size);
  return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
}

namespace {

// --- protobuf's wire format, the few pieces an Event needs ---------------------------------
enum Wire { kVarint = 0, kFixed64 = 1, kBytes = 2, kFixed32 = 5 };

void varint(std::string& out, uint64_t v) {
  while (v >= 0x80) {
    out += static_cast<char>((v & 0x7f) | 0x80);
    v >>= 7;
  }
  out += static_cast<char>(v);
}
void key(std::string& out, int field, Wire wire) {
  varint(out, static_cast<uint64_t>(field) << 3 | wire);
}
void bytes_field(std::string& out, int field, const std::string& bytes) {
  key(out, field, kBytes);
  varint(out, bytes.size());
  out += bytes;
}
void varint_field(std::string& out, int field, uint64_t v) {
  key(out, field, kVarint);
  varint(out, v);
}
template <typename T>
void fixed_field(std::string& out, int field, T v) {
  static_assert(sizeof(T) == 4 || sizeof(T) == 8);
  key(out, field, sizeof(T) == 4 ? kFixed32 : kFixed64);
  char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));  // little-endian hosts only (x86-64, aarch64)
  out.append(raw, sizeof(T));
}

// Field numbers (tensorflow/core/util/event.proto, framework/summary.proto, tensor.proto).
namespace event {
constexpr int kWallTime = 1, kStep = 2, kFileVersion = 3, kSummary = 5;
}
namespace value {
constexpr int kTag = 1, kSimpleValue = 2, kImage = 4, kTensor = 8, kMetadata = 9;
}
namespace image {
constexpr int kHeight = 1, kWidth = 2, kColorspace = 3, kEncoded = 4;
}
constexpr int kSummaryValue = 1;        // Summary.value
constexpr int kMetadataPluginData = 1;  // SummaryMetadata.plugin_data
constexpr int kPluginName = 1;          // SummaryMetadata.PluginData.plugin_name
constexpr int kTensorDtype = 1, kTensorShape = 2, kTensorStringVal = 8;  // TensorProto
constexpr int kDtString = 7;                                             // DataType.DT_STRING

// --- reading -------------------------------------------------------------------------------
struct Reader {
  const unsigned char* p;
  const unsigned char* end;
  bool ok = true;
  bool done() const { return p >= end || !ok; }
  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p >= end) break;
      const unsigned char b = *p++;
      v |= static_cast<uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    ok = false;
    return 0;
  }
  std::string bytes() {
    const uint64_t n = varint();
    if (!ok || n > static_cast<uint64_t>(end - p)) {
      ok = false;
      return {};
    }
    std::string s(reinterpret_cast<const char*>(p), static_cast<size_t>(n));
    p += n;
    return s;
  }
  template <typename T>
  T fixed() {
    T v{};
    if (end - p < static_cast<std::ptrdiff_t>(sizeof(T))) {
      ok = false;
      return v;
    }
    std::memcpy(&v, p, sizeof(T));
    p += sizeof(T);
    return v;
  }
  void skip(int wire) {
    if (wire == kVarint)
      varint();
    else if (wire == kFixed64)
      fixed<uint64_t>();
    else if (wire == kBytes)
      bytes();
    else if (wire == kFixed32)
      fixed<uint32_t>();
    else
      ok = false;
  }
};
// A Reader points into `s`, which must outlive it (a temporary would not: refused).
Reader reader(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  return {p, p + s.size()};
}
Reader reader(const std::string&& s) = delete;

bool parse_value(const std::string& bytes, EventValue& v) {
  Reader r = reader(bytes);
  std::string plugin;
  while (!r.done()) {
    const uint64_t k = r.varint();
    const int field = static_cast<int>(k >> 3), wire = static_cast<int>(k & 7);
    if (field == value::kTag && wire == kBytes) {
      v.tag = r.bytes();
    } else if (field == value::kSimpleValue && wire == kFixed32) {
      v.kind = EventValue::Kind::kScalar;
      v.scalar = r.fixed<float>();
    } else if (field == value::kImage && wire == kBytes) {
      v.kind = EventValue::Kind::kImage;
      const std::string im_bytes = r.bytes();
      Reader im = reader(im_bytes);
      while (!im.done()) {
        const uint64_t ik = im.varint();
        const int f = static_cast<int>(ik >> 3), w = static_cast<int>(ik & 7);
        if (f == image::kHeight && w == kVarint)
          v.height = static_cast<int>(im.varint());
        else if (f == image::kWidth && w == kVarint)
          v.width = static_cast<int>(im.varint());
        else if (f == image::kEncoded && w == kBytes)
          v.data = im.bytes();
        else
          im.skip(w);
      }
      if (!im.ok) return false;
    } else if (field == value::kTensor && wire == kBytes) {
      const std::string t_bytes = r.bytes();
      Reader t = reader(t_bytes);
      while (!t.done()) {
        const uint64_t tk = t.varint();
        const int f = static_cast<int>(tk >> 3), w = static_cast<int>(tk & 7);
        if (f == kTensorStringVal && w == kBytes)
          v.data += t.bytes();
        else
          t.skip(w);
      }
      if (!t.ok) return false;
    } else if (field == value::kMetadata && wire == kBytes) {
      const std::string m_bytes = r.bytes();
      Reader m = reader(m_bytes);
      while (!m.done()) {
        const uint64_t mk = m.varint();
        if ((mk >> 3) == kMetadataPluginData && (mk & 7) == kBytes) {
          const std::string pd_bytes = m.bytes();
          Reader pd = reader(pd_bytes);
          while (!pd.done()) {
            const uint64_t pk = pd.varint();
            if ((pk >> 3) == kPluginName && (pk & 7) == kBytes)
              plugin = pd.bytes();
            else
              pd.skip(static_cast<int>(pk & 7));
          }
        } else {
          m.skip(static_cast<int>(mk & 7));
        }
      }
    } else {
      r.skip(wire);
    }
  }
  if (plugin == "text") v.kind = EventValue::Kind::kText;
  return r.ok;
}

bool parse_event(const std::string& payload, EventRecord& e) {
  Reader r = reader(payload);
  while (!r.done()) {
    const uint64_t k = r.varint();
    const int field = static_cast<int>(k >> 3), wire = static_cast<int>(k & 7);
    if (field == event::kWallTime && wire == kFixed64) {
      e.wall_time = r.fixed<double>();
    } else if (field == event::kStep && wire == kVarint) {
      e.step = static_cast<int64_t>(r.varint());
    } else if (field == event::kFileVersion && wire == kBytes) {
      e.file_version = r.bytes();
    } else if (field == event::kSummary && wire == kBytes) {
      const std::string s_bytes = r.bytes();
      Reader s = reader(s_bytes);
      while (!s.done()) {
        const uint64_t sk = s.varint();
        if ((sk >> 3) == kSummaryValue && (sk & 7) == kBytes) {
          EventValue v;
          if (!parse_value(s.bytes(), v)) return false;
          e.values.push_back(std::move(v));
        } else {
          s.skip(static_cast<int>(sk & 7));
        }
      }
      if (!s.ok) return false;
    } else {
      r.skip(wire);
    }
  }
  return r.ok;
}

uint32_t read_u32(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

bool is_event_file(const fs::path& p) {
  return p.filename().string().rfind("events.out.tfevents.", 0) == 0 &&
         p.string().find(".tmp.") == std::string::npos;
}

std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0 || !name[0]) return "localhost";
  return name;
}

}  // namespace

namespace {

// The records of an event file's bytes `data` (read from `path`), as read_event_file says.
std::vector<EventRecord> parse_records(const std::string& data, const std::string& path, bool* torn,
                                       std::string* damage) {
  std::vector<EventRecord> records;
  if (torn) *torn = false;
  size_t at = 0;
  while (at < data.size()) {
    if (data.size() - at < 12) break;  // the length and its CRC cut short
    uint64_t length;
    std::memcpy(&length, data.data() + at, 8);
    const auto fail = [&](const std::string& what) {
      const std::string text = "the record at byte " + std::to_string(at) + ": " + what;
      if (!damage) throw Error(path, "", text);
      *damage = text;
    };
    if (read_u32(data, at + 8) != masked_crc32c(data.data() + at, 8)) {
      fail("its length's CRC does not match (the file is damaged)");
      return records;
    }
    if (length > data.size() - at - 12 || data.size() - at - 12 - length < 4) {
      if (torn) *torn = true;
      return records;  // the payload or its CRC cut short
    }
    const std::string payload = data.substr(at + 12, static_cast<size_t>(length));
    if (read_u32(data, at + 12 + length) != masked_crc32c(payload.data(), payload.size())) {
      fail("its payload's CRC does not match (the file is damaged)");
      return records;
    }
    EventRecord e;
    if (!parse_event(payload, e)) {
      fail("the payload is not an Event protobuf");
      return records;
    }
    e.begin = at;
    at += 12 + length + 4;
    e.end = at;
    records.push_back(std::move(e));
  }
  if (torn && at < data.size()) *torn = true;
  return records;
}

}  // namespace

std::vector<EventRecord> read_event_file(const std::string& path, bool* torn, std::string* damage) {
  return parse_records(read_file(path), path, torn, damage);
}

EventWriter::EventWriter(const std::string& folder, int64_t keep_until) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (!fs::is_directory(folder))
    throw Error(folder, "", "cannot create the event folder: " + ec.message());
  std::vector<fs::path> existing;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.is_regular_file() && is_event_file(e.path())) existing.push_back(e.path());
  std::sort(existing.begin(), existing.end());
  bool fresh = true;
  if (keep_until >= 0 && !existing.empty()) {
    path_ = existing.back().string();
    bool torn = false;
    const std::string data = read_file(path_);
    const std::vector<EventRecord> records = parse_records(data, path_, &torn, &damage_);
    std::string kept;
    for (const auto& r : records)
      if (r.step <= keep_until || !r.file_version.empty())
        kept.append(data, r.begin, r.end - r.begin);
      else
        ++dropped_;
    if (torn || !damage_.empty()) ++dropped_;
    if (kept.size() != data.size()) write_file_atomic(path_, kept);
    fresh = kept.empty();
    continued_ = !fresh;
  } else {
    for (const auto& p : existing) fs::remove(p, ec);
    const auto now = std::chrono::system_clock::now().time_since_epoch();
    path_ = (fs::path(folder) /
             ("events.out.tfevents." +
              std::to_string(std::chrono::duration_cast<std::chrono::seconds>(now).count()) + "." +
              host_name()))
                .string();
  }
  fd_ = open(path_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error(path_, "", "cannot open for appending: " + write_error(errno));
  if (fresh) write_event(0, "", "brain.Event:2");
}

EventWriter::~EventWriter() {
  if (fd_ >= 0) close(fd_);
}

void EventWriter::write_event(int64_t step, const std::string& summary,
                              const std::string& file_version) {
  const double wall =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::string payload;
  fixed_field(payload, event::kWallTime, wall);
  varint_field(payload, event::kStep, static_cast<uint64_t>(step));
  if (!file_version.empty()) bytes_field(payload, event::kFileVersion, file_version);
  if (!summary.empty()) bytes_field(payload, event::kSummary, summary);
  // The whole record in one buffer, written by one write(2).
  std::string record;
  const uint64_t length = payload.size();
  record.append(reinterpret_cast<const char*>(&length), 8);
  const uint32_t length_crc = masked_crc32c(record.data(), 8);
  record.append(reinterpret_cast<const char*>(&length_crc), 4);
  record += payload;
  const uint32_t payload_crc = masked_crc32c(payload.data(), payload.size());
  record.append(reinterpret_cast<const char*>(&payload_crc), 4);
  write_all(fd_, record.data(), record.size(), path_);
}

void EventWriter::scalars(int64_t step, const std::vector<std::pair<std::string, double>>& values) {
  std::string summary;
  for (const auto& [tag, v] : values) {
    if (!std::isfinite(v)) continue;
    std::string value;
    bytes_field(value, value::kTag, tag);
    fixed_field(value, value::kSimpleValue, static_cast<float>(v));
    bytes_field(summary, kSummaryValue, value);
  }
  if (!summary.empty()) write_event(step, summary, "");
}

void EventWriter::image(const std::string& tag, int64_t step, const std::string& png) {
  static const char kSignature[] = "\x89PNG\r\n\x1a\n";
  if (png.size() < 26 || png.compare(0, 8, kSignature, 8) != 0 || png.compare(12, 4, "IHDR") != 0)
    throw Error(path_, tag, "an image event takes a PNG (its signature and IHDR are missing)");
  const auto be32 = [&](size_t at) {
    const auto* b = reinterpret_cast<const unsigned char*>(png.data() + at);
    return static_cast<uint64_t>(b[0]) << 24 | b[1] << 16 | b[2] << 8 | b[3];
  };
  std::string im;
  varint_field(im, image::kHeight, be32(20));
  varint_field(im, image::kWidth, be32(16));
  // Channels from the PNG's colour type: 6 RGBA, 2 RGB, 0 grey, 4 grey + alpha.
  const int colour = static_cast<unsigned char>(png[25]);
  varint_field(im, image::kColorspace, colour == 6 ? 4 : colour == 2 ? 3 : colour == 4 ? 2 : 1);
  bytes_field(im, image::kEncoded, png);
  std::string value;
  bytes_field(value, value::kTag, tag);
  bytes_field(value, value::kImage, im);
  std::string summary;
  bytes_field(summary, kSummaryValue, value);
  write_event(step, summary, "");
}

void EventWriter::text(const std::string& tag, int64_t step, const std::string& markdown) {
  std::string plugin, metadata, tensor, value, summary;
  bytes_field(plugin, kPluginName, "text");
  bytes_field(metadata, kMetadataPluginData, plugin);
  varint_field(tensor, kTensorDtype, kDtString);
  bytes_field(tensor, kTensorShape, "");  // a scalar: no dims
  bytes_field(tensor, kTensorStringVal, markdown);
  bytes_field(value, value::kTag, tag);
  bytes_field(value, value::kTensor, tensor);
  bytes_field(value, value::kMetadata, metadata);
  bytes_field(summary, kSummaryValue, value);
  write_event(step, summary, "");
}

}  // namespace itorl::core
