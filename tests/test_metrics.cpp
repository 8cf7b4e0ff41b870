#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "tests/test_support.h"

using namespace itorl::core;

TEST(Metrics, CsvRoundTripAndAppendKeepsColumns) {
  itorl::testing::TempDir dir;
  const std::string path = dir.file("metrics.csv");
  {
    MetricsWriter w(path, MetricsWriter::Format::kCsv, false);
    w.write({{"step", 1}, {"loss", 0.5}});
    w.write({{"step", 2}});  // loss missing: empty cell
  }
  {
    MetricsWriter w(path, MetricsWriter::Format::kCsv, true);  // a resumed run
    w.write({{"step", 3}, {"loss", 0.25}});
  }
  const MetricsTable t = read_metrics_csv(path);
  EXPECT_EQ(t.columns, (std::vector<std::string>{"loss", "step"}));
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.column("step"), (std::vector<double>{1, 2, 3}));
  EXPECT_TRUE(std::isnan(t.column("loss")[1]));
  EXPECT_EQ(t.column("loss")[2], 0.25);
}

// A run resumed by code that logs a metric its file has no column for: the file gains the
// column (name order, as a new file's), empty in the rows before, and the rows stay.
TEST(Metrics, ANewMetricWidensTheFileAndLeavesEarlierRowsEmptyInIt) {
  itorl::testing::TempDir dir;
  const std::string path = dir.file("metrics.csv");
  {
    MetricsWriter w(path, MetricsWriter::Format::kCsv, false);
    w.write({{"step", 1}, {"loss", 0.5}});
    w.write({{"step", 2}, {"loss", 0.25}});
  }
  {
    MetricsWriter w(path, MetricsWriter::Format::kCsv, true);
    w.write({{"step", 3}, {"loss", 0.125}, {"new_metric", 7}});
    w.write({{"step", 4}, {"new_metric", 8}});
    EXPECT_EQ(w.columns(), (std::vector<std::string>{"loss", "new_metric", "step"}));
  }
  const MetricsTable t = read_metrics_csv(path);
  EXPECT_EQ(t.columns, (std::vector<std::string>{"loss", "new_metric", "step"}));
  EXPECT_EQ(t.column("step"), (std::vector<double>{1, 2, 3, 4}));
  const auto m = t.column("new_metric");
  EXPECT_TRUE(std::isnan(m[0]) && std::isnan(m[1]));
  EXPECT_EQ(m[2], 7);
  EXPECT_EQ(m[3], 8);
  EXPECT_EQ(t.column("loss")[1], 0.25);
  EXPECT_TRUE(std::isnan(t.column("loss")[3]));
}

TEST(Metrics, ARowThatCannotBeWrittenIsCutOffAndTheTableStaysValid) {
  itorl::testing::TempDir dir;
  const std::string path = dir.file("m.csv");
  {
    MetricsWriter w(path, MetricsWriter::Format::kCsv);
    w.write({{"a", 1}, {"b", 2}});
  }
  const auto before = std::filesystem::file_size(path);
  {
    MetricsWriter w(path, MetricsWriter::Format::kCsv);
    std::map<std::string, double> row = {{"a", 3}, {"b", 4}};
    const itorl::testing::FileSizeLimit limit(before + 3);  // part of the row would fit
    try {
      w.write(row);
      FAIL() << "wrote past the file-size limit";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(std::filesystem::file_size(path), before);
  MetricsWriter(path, MetricsWriter::Format::kCsv).write({{"a", 5}, {"b", 6}});
  const MetricsTable t = read_metrics_csv(path);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.column("a"), (std::vector<double>{1, 5}));
}

TEST(Metrics, JsonLinesAreOneObjectPerRow) {
  itorl::testing::TempDir dir;
  const std::string path = dir.file("m.jsonl");
  {
    MetricsWriter w(path, MetricsWriter::Format::kJsonLines, false);
    w.write({{"a", 1}, {"b", NAN}});
    w.write({{"a", 2}});
  }
  EXPECT_EQ(read_file(path), "{\"a\":1,\"b\":null}\n{\"a\":2}\n");
}

TEST(Progress, LineShowsCountRateAndEta) {
  Progress p("demos", 10, "demos", 0.0, nullptr);
  p.update(5, "note");
  const std::string line = p.line();
  EXPECT_NE(line.find("5/10 demos"), std::string::npos) << line;
  EXPECT_NE(line.find("50.0%"), std::string::npos) << line;
  EXPECT_NE(line.find("ETA"), std::string::npos) << line;
  EXPECT_NE(line.find("note"), std::string::npos) << line;
  EXPECT_EQ(format_duration(3723), "1:02:03");
  Progress resumed("train", 100, "steps", 0.0, nullptr);
  resumed.set_start(90);  // a resumed job: the rate counts only what this sitting did
  resumed.update(95);
  EXPECT_NE(resumed.line().find("95/100"), std::string::npos);
  EXPECT_EQ(format_duration(83), "1:23");
}

// A training's warm-up (random actions, no updates) runs 10x faster than what follows: the ETA
// must come from the recent rate, not climb from a low start as the slower phase goes on.
TEST(Progress, TheEtaFollowsTheRecentRateNotAFastFirstPhase) {
  double now = 0;
  Progress p("train", 100000, "steps", 0.0, nullptr);
  p.set_clock([&] { return now; });
  for (int t = 0; t < 10; ++t) {  // 1000 steps/s
    now = t;
    p.update(1000 * t);
  }
  for (int t = 10; t <= 100; ++t) {  // then 100 steps/s
    now = t;
    p.update(10000 + 100 * (t - 9));
  }
  // At 100 s: 19,100 done, 80,900 left at 100/s, 809 s; the average since the start (191/s)
  // would say 424 s and climb from there.
  EXPECT_NEAR(p.rate(), 100.0, 1e-9);
  const std::string line = p.line();
  EXPECT_NE(line.find("ETA 13m29s"), std::string::npos) << line;
  EXPECT_EQ(format_eta(42), "42s");
  EXPECT_EQ(format_eta(2584), "43m04s");
  EXPECT_EQ(format_eta(6480), "1h48m");
  EXPECT_EQ(format_eta(7190), "2h00m");  // 1h59m50s to the nearest minute
  EXPECT_EQ(format_eta(NAN), "?");
}

TEST(Progress, ATimeBudgetShortensTheEtaWhenItEndsTheJobFirst) {
  Progress p("train", 1000000000000000, "steps", 0.0, nullptr);
  p.set_time_limit(600);  // a 10-minute budget, far less than 1e15 steps will take
  p.update(1);
  const std::string line = p.line();
  EXPECT_NE(line.find("ETA 10m00s (time budget)"), std::string::npos) << line;
  Progress quick("train", 10, "steps", 0.0, nullptr);
  quick.set_time_limit(3600);
  quick.update(9);  // at this rate the count ends long before the hour
  EXPECT_EQ(quick.line().find("time budget"), std::string::npos) << quick.line();
}
