#pragma once
// core::EventWriter: a run's TensorBoard event stream (runs/<name>/tb/events.out.tfevents.*),
// written as training goes so that `tensorboard --logdir runs/` shows every run.
//
// The format is TFRecord framing: for each record a little-endian uint64 length, the masked
// CRC-32C of those 8 bytes, the payload, the masked CRC-32C of the payload. Each payload is an
// `Event` protobuf (wall_time 1, step 2, file_version 3 = "brain.Event:2" in the first record,
// summary 5) holding a `Summary` of `Value`s (tag 1, simple_value 2, image 4, tensor 8,
// metadata 9). The few fields used are encoded here by hand from those published field
// numbers; tests/tensorboard/event.proto is the same schema for an independent reader. CRC-32C
// is ISA-L's (libisal).
//
// Every record goes to the file in one write(2) on an O_APPEND descriptor: a crash (SIGKILL
// included) loses at most the record being written and never touches the ones before it; the
// reader here, and TensorBoard's, stop at a record cut short.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace itorl::core {

/// CRC-32C (Castagnoli) of `size` bytes: 0xE3069283 for "123456789".
uint32_t crc32c(const void* data, size_t size);
/// TFRecord's masked CRC-32C: ((crc >> 15) | (crc << 17)) + 0xa282ead8.
uint32_t masked_crc32c(const void* data, size_t size);

/// One value of an event as read back.
struct EventValue {
  enum class Kind { kScalar, kImage, kText, kOther };
  std::string tag;
  Kind kind = Kind::kOther;
  double scalar = 0;  ///< kScalar (stored as float32)
  std::string data;   ///< kImage: the encoded image (PNG); kText: the text
  int width = 0, height = 0;
};

/// One record of an event file as read back.
struct EventRecord {
  double wall_time = 0;
  int64_t step = 0;
  std::string file_version;  ///< "brain.Event:2" in the first record, empty after
  std::vector<EventValue> values;
  size_t begin = 0, end = 0;  ///< the record's bytes in the file: [begin, end)
};

/// Every whole record of an event file, in order. A record cut short at the end (a crash
/// while writing it) ends the list and sets `*torn`. A CRC that does not match, or a payload
/// that is not an Event, is an Error naming the file and the record's byte offset; with
/// `damage` given it ends the list instead, and *damage says what and where.
std::vector<EventRecord> read_event_file(const std::string& path, bool* torn = nullptr,
                                         std::string* damage = nullptr);

class EventWriter {
 public:
  /// The event stream in `folder` (created if missing).
  /// - `keep_until` < 0, a new run: a new file events.out.tfevents.<unix time>.<host> that
  ///   begins with the file_version record; event files already in the folder (of a run that
  ///   starts over) are removed.
  /// - `keep_until` >= 0, a resumed run: the newest event file in the folder continues, first
  ///   cut back (atomically) to its records of step <= keep_until, dropping a record cut short
  ///   and everything from a damaged record on (damage() says what); a resumed run thus
  ///   appends and never repeats a step. No file there: a new one.
  explicit EventWriter(const std::string& folder, int64_t keep_until = -1);
  ~EventWriter();
  EventWriter(const EventWriter&) = delete;
  EventWriter& operator=(const EventWriter&) = delete;

  const std::string& path() const { return path_; }
  /// Records dropped when a resumed stream was cut back (0 for a new one).
  int dropped() const { return dropped_; }
  /// What was damaged in a resumed stream (a CRC, a payload), or "".
  const std::string& damage() const { return damage_; }
  /// True when an existing stream goes on (a resumed run's), false for a new file.
  bool continued() const { return continued_; }

  /// One event holding every (tag, value) pair as a scalar (float32, as TensorBoard stores
  /// them). Non-finite values are left out; nothing is written when none is left.
  void scalars(int64_t step, const std::vector<std::pair<std::string, double>>& values);
  /// An image event: `png` is the encoded PNG (its size is read from its header); an Error
  /// if it is not a PNG.
  void image(const std::string& tag, int64_t step, const std::string& png);
  /// A text event for TensorBoard's text plugin (a string tensor, rendered as Markdown).
  void text(const std::string& tag, int64_t step, const std::string& markdown);

 private:
  void write_event(int64_t step, const std::string& summary, const std::string& file_version);
  std::string path_;
  int fd_ = -1;
  int dropped_ = 0;
  bool continued_ = false;
  std::string damage_;
};

}  // namespace itorl::core
