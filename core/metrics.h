#pragma once
// core::MetricsWriter: training metrics as CSV (one column per metric, a header line) and/or
// JSON lines (one object per row). Rows are appended, each with a single write and a flush, so
// a crash loses at most the row being written and never leaves half a row.

#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace itorl::core {

/// Appends rows of named numbers. The CSV columns are fixed by the first row (or by the
/// header of an existing file when appending after a resume); a later row with a new name is
/// an Error, a missing name is written empty. Not thread-safe.
class MetricsWriter {
 public:
  enum class Format { kCsv, kJsonLines };
  /// Opens `path` for appending (creating it); `append` false truncates it first.
  MetricsWriter(std::string path, Format format, bool append = true);
  ~MetricsWriter();
  MetricsWriter(const MetricsWriter&) = delete;
  MetricsWriter& operator=(const MetricsWriter&) = delete;

  /// Writes one row; keys are written in the column order (CSV) or sorted (JSON lines). A key
  /// the CSV file has no column for widens the file: it is rewritten with the new column, empty
  /// in the rows before (a run resumed by code that logs more).
  void write(const std::map<std::string, double>& row);
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  void widen(const std::vector<std::string>& added);
  std::string path_;
  Format format_;
  FILE* file_ = nullptr;
  std::vector<std::string> columns_;
};

/// The cells of one CSV line (no quoting: MetricsWriter writes none); a trailing comma is an
/// empty last cell.
std::vector<std::string> split_csv(const std::string& line);

/// Reads a CSV written by MetricsWriter: the header and the rows (empty cells are NaN).
struct MetricsTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  /// The column named `name`; an Error if there is none.
  std::vector<double> column(const std::string& name) const;
};
MetricsTable read_metrics_csv(const std::string& path);

}  // namespace itorl::core
