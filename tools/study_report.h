#pragma once
// The report of `itorl suite`: table.md and table.csv (paper Table 1 layout, a column per task and
// split, labels and splits from the suite registry; table.md also at equal env steps, as
// table_steps.csv), runs.csv and plots/<task>.png, from the finished runs of a study.

#include <utility>
#include <vector>

#include "core/line_plot.h"
#include "tools/study_file.h"

namespace itorl::tools {

/// Writes <out>/table.md, table.csv, table_steps.csv, runs.csv and plots/ from the study's
/// finished runs.
void write_results(const Study& s, const std::vector<StudyRun>& runs);

/// A point of the sweep plot: the mean of `success` (one final rate per seed) and its standard
/// error, the seeds' sample std / sqrt(n) for two or more, else the one evaluation's own
/// (`success_se`, one per rate: final.json's binomial error, NaN when unknown). An Error when
/// `success` is empty or the two lists differ in length.
std::pair<double, double> mean_and_standard_error(const std::vector<double>& success,
                                                  const std::vector<double>& success_se);

/// What task_curves draws success against.
enum class CurveX { kMinutes, kEnvSteps };

/// The held-out success (`split`) of every method on `task` against training minutes
/// (plots/<task>.png, itorl report --study) or env steps in thousands (plots/<task>_steps.png),
/// the mean over the finished seeds with each seed interpolated at the others' evaluation
/// points; a method that does not train (track) as a level line at its mean final success over
/// seeds, "<method> (no training)", across the trained curves. `*drawn` is set to the number of
/// trained series (the level lines are drawn only beside at least one).
core::LinePlot task_curves(const std::string& task, const std::string& split,
                           const std::vector<std::string>& methods,
                           const std::vector<StudyRun>& runs, size_t* drawn,
                           CurveX x_axis = CurveX::kMinutes);

}  // namespace itorl::tools
