#pragma once
// The report of `itorl suite`: table.md and table.csv (paper Table 1 layout, a column per task and
// split, labels and splits from the suite registry), runs.csv and plots/<task>.png, from the
// finished runs of a study.

#include <vector>

#include "tools/study_file.h"

namespace itorl::tools {

/// Writes <out>/table.md, table.csv, runs.csv and plots/ from the study's finished runs.
void write_results(const Study& s, const std::vector<StudyRun>& runs);

}  // namespace itorl::tools
