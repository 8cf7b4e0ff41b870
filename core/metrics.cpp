#include "core/metrics.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace itorl::core {
namespace {

std::string number(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", v);
  return buffer;
}

}  // namespace

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

MetricsWriter::MetricsWriter(std::string path, Format format, bool append)
    : path_(std::move(path)), format_(format) {
  if (format_ == Format::kCsv && append) {
    std::ifstream existing(path_);
    std::string header;
    if (existing && std::getline(existing, header) && !header.empty()) columns_ = split_csv(header);
  }
  file_ = std::fopen(path_.c_str(), append ? "a" : "w");
  if (!file_) throw Error(path_, "", "cannot open for writing: " + write_error(errno));
  std::setvbuf(file_, nullptr, _IONBF, 0);  // each row one write(2): nothing left in a buffer
}

MetricsWriter::~MetricsWriter() {
  if (file_) std::fclose(file_);
}

void MetricsWriter::write(const std::map<std::string, double>& row) {
  std::string text;
  if (format_ == Format::kJsonLines) {
    text = "{";
    bool first = true;
    for (const auto& [key, value] : row) {
      text +=
          (first ? "\"" : ",\"") + key + "\":" + (std::isfinite(value) ? number(value) : "null");
      first = false;
    }
    text += "}\n";
  } else {
    if (columns_.empty()) {
      for (const auto& entry : row) columns_.push_back(entry.first);
      for (size_t i = 0; i < columns_.size(); ++i) text += (i ? "," : "") + columns_[i];
      text += "\n";
    }
    std::vector<std::string> added;
    for (const auto& entry : row)
      if (std::find(columns_.begin(), columns_.end(), entry.first) == columns_.end())
        added.push_back(entry.first);
    if (!added.empty()) widen(added);
    for (size_t i = 0; i < columns_.size(); ++i) {
      const auto it = row.find(columns_[i]);
      text += (i ? "," : "") + (it == row.end() ? std::string() : number(it->second));
    }
    text += "\n";
  }
  // A row is written whole or not at all: a failed write (a full disk) is cut back off, so
  // the file stays a valid table and a resumed run appends after its last complete row.
  std::fseek(file_, 0, SEEK_END);
  const long before = std::ftell(file_);
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() || std::fflush(file_) != 0) {
    const int error = errno;
    std::clearerr(file_);
    if (before >= 0 && ftruncate(fileno(file_), before) == 0) std::fseek(file_, before, SEEK_SET);
    throw Error(path_, "", "cannot write a row: " + write_error(error));
  }
}

void MetricsWriter::widen(const std::vector<std::string>& added) {
  // A row with a metric the file has no column for (a run resumed by newer code that logs
  // more): the file is rewritten with the columns of both, in name order as a new file's are,
  // earlier rows empty in the new ones; written whole or not at all.
  std::vector<std::string> columns = columns_;
  columns.insert(columns.end(), added.begin(), added.end());
  std::sort(columns.begin(), columns.end());
  std::vector<size_t> from;  // new column i is old column from[i], or npos
  for (const auto& c : columns) {
    const auto it = std::find(columns_.begin(), columns_.end(), c);
    from.push_back(it == columns_.end() ? std::string::npos
                                        : static_cast<size_t>(it - columns_.begin()));
  }
  std::ifstream in(path_);
  std::string line, text;
  for (size_t i = 0; i < columns.size(); ++i) text += (i ? "," : "") + columns[i];
  text += "\n";
  std::getline(in, line);  // the old header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const std::vector<std::string> cells = split_csv(line);
    for (size_t i = 0; i < columns.size(); ++i)
      text += (i ? "," : "") +
              (from[i] != std::string::npos && from[i] < cells.size() ? cells[from[i]] : "");
    text += "\n";
  }
  in.close();
  std::fclose(file_);
  file_ = nullptr;
  write_file_atomic(path_, text);
  file_ = std::fopen(path_.c_str(), "a");
  if (!file_) throw Error(path_, "", "cannot open for writing: " + write_error(errno));
  std::setvbuf(file_, nullptr, _IONBF, 0);
  columns_ = columns;
}

std::vector<double> MetricsTable::column(const std::string& name) const {
  for (size_t c = 0; c < columns.size(); ++c)
    if (columns[c] == name) {
      std::vector<double> out;
      for (const auto& row : rows) out.push_back(c < row.size() ? row[c] : NAN);
      return out;
    }
  throw Error("", name, "no such metrics column");
}

MetricsTable read_metrics_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path, "", "cannot open");
  MetricsTable table;
  std::string line;
  if (!std::getline(in, line)) return table;
  table.columns = split_csv(line);
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    std::vector<double> row;
    for (const auto& cell : split_csv(line)) {
      if (cell.empty()) {
        row.push_back(NAN);
        continue;
      }
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || *end != '\0')
        throw Error(path, "line " + std::to_string(line_number), "not a number: '" + cell + "'");
      row.push_back(v);
    }
    if (row.size() != table.columns.size())
      throw Error(path, "line " + std::to_string(line_number),
                  "expected " + std::to_string(table.columns.size()) + " cells, got " +
                      std::to_string(row.size()));
    table.rows.push_back(std::move(row));
  }
  return table;
}

}  // namespace itorl::core
