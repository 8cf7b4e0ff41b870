// core::EventWriter and read_event_file: TensorBoard's TFRecord framing and Event fields read
// back, a resumed stream cut back to its checkpoint, records cut short or damaged, and a
// SIGKILL mid-stream that loses at most the record being written. (An independent reader,
// Debian's protobuf and crc32c for Python, checks a real run's stream: tensorboard/.)

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "core/atomic_file.h"
#include "core/canvas.h"
#include "core/error.h"
#include "core/tfevents.h"
#include "tests/test_support.h"

using namespace itorl;
namespace fs = std::filesystem;

namespace {

std::vector<int64_t> steps_of(const std::vector<core::EventRecord>& records) {
  std::vector<int64_t> steps;
  for (const auto& r : records) steps.push_back(r.step);
  return steps;
}

std::string a_png(const itorl::testing::TempDir& dir, int width, int height) {
  core::Canvas c(width, height, {0, 0, 1, 1});
  c.clear();
  c.circle({0.5, 0.5}, 10, core::colors::kBlack);
  const std::string path = dir.file("picture.png");
  c.save(path);
  return core::read_file(path);
}

}  // namespace

TEST(TfEvents, Crc32cIsCastagnolisAndTheMaskIsTfRecords) {
  EXPECT_EQ(core::crc32c("123456789", 9), 0xE3069283u);  // the standard check value
  EXPECT_EQ(core::crc32c("", 0), 0u);
  const uint32_t crc = core::crc32c("abc", 3);
  EXPECT_EQ(core::masked_crc32c("abc", 3), ((crc >> 15) | (crc << 17)) + 0xa282ead8u);
}

TEST(TfEvents, AStreamReadsBackItsVersionScalarsImagesAndText) {
  const itorl::testing::TempDir dir;
  const std::string png = a_png(dir, 120, 80);
  std::string path;
  {
    core::EventWriter w(dir.file("tb"));
    path = w.path();
    EXPECT_FALSE(w.continued());
    w.text("config", 0, "    {\"seed\": 1}\n");
    w.scalars(100, {{"eval/seen", 0.25}, {"loss/critic", 1.5e-3}, {"eval/new_map", NAN}});
    w.scalars(200, {{"eval/seen", NAN}});  // nothing finite: no record
    w.image("episode/new_demo_0", 200, png);
  }
  EXPECT_EQ(fs::path(path).parent_path(), fs::path(dir.file("tb")));
  EXPECT_EQ(fs::path(path).filename().string().rfind("events.out.tfevents.", 0), 0u) << path;
  bool torn = true;
  const auto records = core::read_event_file(path, &torn);
  EXPECT_FALSE(torn);
  ASSERT_EQ(records.size(), 4u);
  EXPECT_EQ(records[0].file_version, "brain.Event:2");
  EXPECT_TRUE(records[0].values.empty());
  EXPECT_GT(records[0].wall_time, 1.6e9);  // seconds since 1970
  ASSERT_EQ(records[1].values.size(), 1u);
  EXPECT_EQ(records[1].values[0].kind, core::EventValue::Kind::kText);
  EXPECT_EQ(records[1].values[0].tag, "config");
  EXPECT_EQ(records[1].values[0].data, "    {\"seed\": 1}\n");
  EXPECT_EQ(records[2].step, 100);
  ASSERT_EQ(records[2].values.size(), 2u) << "the NaN is left out";
  EXPECT_EQ(records[2].values[0].tag, "eval/seen");
  EXPECT_EQ(records[2].values[0].kind, core::EventValue::Kind::kScalar);
  EXPECT_EQ(records[2].values[0].scalar, 0.25);
  EXPECT_EQ(records[2].values[1].scalar, static_cast<float>(1.5e-3));
  EXPECT_EQ(records[3].step, 200);
  ASSERT_EQ(records[3].values.size(), 1u);
  EXPECT_EQ(records[3].values[0].kind, core::EventValue::Kind::kImage);
  EXPECT_EQ(records[3].values[0].width, 120);
  EXPECT_EQ(records[3].values[0].height, 80);
  EXPECT_EQ(records[3].values[0].data, png);
  EXPECT_EQ(records[3].end, fs::file_size(path));
}

TEST(TfEvents, AnImageEventRefusesBytesThatAreNotAPng) {
  const itorl::testing::TempDir dir;
  core::EventWriter w(dir.file("tb"));
  EXPECT_THROW(w.image("x", 1, "GIF89a not a png at all, not at all"), core::Error);
  EXPECT_EQ(core::read_event_file(w.path()).size(), 1u) << "nothing written for it";
}

TEST(TfEvents, AResumedStreamDropsTheStepsAfterItsCheckpointAndNeverRepeatsOne) {
  const itorl::testing::TempDir dir;
  std::string path;
  {
    core::EventWriter w(dir.file("tb"));
    path = w.path();
    w.text("config", 0, "c");
    for (int64_t step : {10, 20, 30, 40}) w.scalars(step, {{"eval/seen", step / 100.0}});
  }
  {
    core::EventWriter w(dir.file("tb"), 20);  // the checkpoint was at 20: 30 and 40 repeat
    EXPECT_EQ(w.path(), path);
    EXPECT_TRUE(w.continued());
    EXPECT_EQ(w.dropped(), 2);
    for (int64_t step : {30, 40}) w.scalars(step, {{"eval/seen", step / 50.0}});
  }
  const auto records = core::read_event_file(path);
  EXPECT_EQ(steps_of(records), (std::vector<int64_t>{0, 0, 10, 20, 30, 40}));
  EXPECT_EQ(records[4].values[0].scalar, static_cast<float>(30 / 50.0)) << "the resumed value";
  EXPECT_EQ(records[0].file_version, "brain.Event:2");
  EXPECT_TRUE(records[2].file_version.empty()) << "one version record only";
  EXPECT_EQ(itorl::testing::count_files(dir.file("tb")), 1);
}

TEST(TfEvents, ANewRunReplacesTheEventFilesOfAnEarlierStart) {
  const itorl::testing::TempDir dir;
  const std::string old = dir.file("tb/events.out.tfevents.1000.somewhere");
  {
    core::EventWriter w(dir.file("tb"));
    w.scalars(5, {{"a", 1}});
    fs::rename(w.path(), old);
  }
  core::write_file_atomic(dir.file("tb/notes.txt"), "a user's file\n");
  core::EventWriter w(dir.file("tb"));
  EXPECT_NE(w.path(), old);
  EXPECT_FALSE(fs::exists(old));
  EXPECT_TRUE(fs::exists(dir.file("tb/notes.txt"))) << "only event files go";
  EXPECT_EQ(core::read_event_file(w.path()).size(), 1u);
}

TEST(TfEvents, ARecordCutShortEndsTheReadAndIsDroppedWhenTheStreamResumes) {
  const itorl::testing::TempDir dir;
  std::string path;
  {
    core::EventWriter w(dir.file("tb"));
    path = w.path();
    w.scalars(10, {{"a", 1}});
    w.scalars(20, {{"a", 2}});
  }
  const auto whole = core::read_event_file(path);
  ASSERT_EQ(whole.size(), 3u);
  // A crash while the last record was written: only part of it reached the file.
  for (size_t cut : {size_t{5}, size_t{12}, whole.back().end - whole.back().begin - 1}) {
    const std::string bytes = core::read_file(path);
    const std::string cut_path = dir.file("cut");
    core::write_file_atomic(cut_path, bytes.substr(0, whole.back().begin + cut));
    bool torn = false;
    EXPECT_EQ(steps_of(core::read_event_file(cut_path, &torn)), (std::vector<int64_t>{0, 10}))
        << "cut at " << cut;
    EXPECT_TRUE(torn) << "cut at " << cut;
  }
  core::write_file_atomic(path, core::read_file(path).substr(0, whole.back().end - 3));
  {
    core::EventWriter w(dir.file("tb"), 1000);
    EXPECT_EQ(w.dropped(), 1);
    EXPECT_TRUE(w.damage().empty());
    w.scalars(20, {{"a", 3}});
  }
  bool torn = true;
  const auto records = core::read_event_file(path, &torn);
  EXPECT_FALSE(torn);
  EXPECT_EQ(steps_of(records), (std::vector<int64_t>{0, 10, 20}));
  EXPECT_EQ(records.back().values[0].scalar, 3);
}

TEST(TfEvents, ADamagedRecordIsNamedAndAResumedStreamGoesOnFromTheRecordBeforeIt) {
  const itorl::testing::TempDir dir;
  std::string path;
  std::vector<core::EventRecord> whole;
  {
    core::EventWriter w(dir.file("tb"));
    path = w.path();
    for (int64_t step : {10, 20, 30}) w.scalars(step, {{"a", 1}});
  }
  whole = core::read_event_file(path);
  std::string bytes = core::read_file(path);
  bytes[whole[2].begin + 14] ^= 0x40;  // a payload byte of the record of step 20
  core::write_file_atomic(path, bytes);
  try {
    core::read_event_file(path);
    FAIL() << "a damaged payload was read";
  } catch (const core::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("byte " + std::to_string(whole[2].begin)), std::string::npos) << what;
    EXPECT_NE(what.find("CRC"), std::string::npos) << what;
  }
  core::EventWriter w(dir.file("tb"), 1000);
  EXPECT_NE(w.damage().find("CRC"), std::string::npos) << w.damage();
  w.scalars(20, {{"a", 2}});
  EXPECT_EQ(steps_of(core::read_event_file(path)), (std::vector<int64_t>{0, 10, 20}));
}

TEST(TfEvents, ASigkillMidStreamLosesAtMostTheRecordBeingWritten) {
  const itorl::testing::TempDir dir;
  const std::string folder = dir.file("tb");
  // Large records (a kill often lands inside one's write(2): the kernel then stops the copy at
  // a page, a write cut short), a millisecond apart: some 30-80 records per trial.
  const std::string big(1 << 20, 'x');
  for (int trial = 0; trial < 5; ++trial) {
    fs::remove_all(folder);  // the last trial's stream: its size must not end the wait below
    // The child tells through a pipe each record it has written (the call returned).
    int written[2];
    ASSERT_EQ(pipe(written), 0);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      close(written[0]);
      core::EventWriter w(folder);
      for (int64_t record = 1;; ++record) {
        const int64_t step = (record + 1) / 2;
        if (record % 2)
          w.scalars(step, {{"a", static_cast<double>(step)}});
        else
          w.text("t", step, big);
        if (::write(written[1], &record, sizeof record) != sizeof record) _exit(1);
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    }
    close(written[1]);
    // Killed once the stream holds a few records (however busy the machine is).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    const uintmax_t enough = (3u + static_cast<unsigned>(trial)) << 20;
    for (;;) {
      std::error_code ec;
      uintmax_t size = 0;
      for (const auto& e : fs::directory_iterator(folder, ec)) size += fs::file_size(e.path(), ec);
      if (size >= enough || std::chrono::steady_clock::now() > deadline) break;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    int64_t reported = 0, r = 0;
    while (read(written[0], &r, sizeof r) == sizeof r) reported = r;
    close(written[0]);
    std::string path;
    for (const auto& e : fs::directory_iterator(folder)) path = e.path().string();
    bool torn = false;
    std::vector<core::EventRecord> records;
    ASSERT_NO_THROW(records = core::read_event_file(path, &torn)) << "trial " << trial;
    ASSERT_GT(records.size(), 3u) << "trial " << trial << ": the child wrote nothing";
    // Every record whose write returned is in the file (nothing buffered in the process).
    EXPECT_GE(static_cast<int64_t>(records.size()) - 1, reported) << "trial " << trial;
    EXPECT_LE(static_cast<int64_t>(records.size()) - 1, reported + 1) << "trial " << trial;
    // Every record up to the last whole one is intact and in order.
    for (size_t i = 1; i < records.size(); ++i) {
      EXPECT_EQ(records[i].step, static_cast<int64_t>((i + 1) / 2)) << "record " << i;
      if (i % 2 == 1)
        EXPECT_EQ(records[i].values.at(0).scalar, static_cast<float>((i + 1) / 2));
      else
        EXPECT_EQ(records[i].values.at(0).data, big);
    }
    // The stream resumes after the last whole record, whatever the kill cut.
    core::EventWriter again(folder, records.back().step);
    again.scalars(records.back().step + 1, {{"a", -1}});
    EXPECT_EQ(core::read_event_file(path).back().step, records.back().step + 1);
  }
}
