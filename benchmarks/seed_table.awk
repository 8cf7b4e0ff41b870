# A study's rows over seeds, from its runs.csv (itorl suite writes it):
#   awk -f benchmarks/seed_table.awk benchmarks/results/<study>/runs.csv
#   awk -v task=maze/multi/obs/coord -f benchmarks/seed_table.awk ...   # one task's runs only
# (without task, a method's runs on every task of the study pool into its one row).
# Per row and split: the mean of the seeds' final success, ± its standard error, and in brackets
# the two estimates that error is the larger of:
#   s: the seeds' spread, sample std / sqrt(n) (each run's rate carries its own episode noise
#      too, so this estimates the whole error, but from n - 1 = 1 degree of freedom at 2 seeds);
#   b: the binomial standard error of all the row's episodes pooled, sqrt(p (1 - p) / episodes),
#      the error there would be if the seeds did not differ at all: a floor.
# Columns are found by name; a split with no episodes (a single-map task's new_map) prints "–".
BEGIN { FS = ","; split("seen new_demo new_map", names, " ") }
NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
task != "" && $col["task"] != task { next }
{
  row = $col["method"]
  if (!(row in runs)) order[++rows] = row
  runs[row]++
  for (k = 1; k <= 3; k++) {
    s = names[k]; p = $col[s]; e = $col[s "_episodes"]
    if (p == "" || e == "") continue
    sum[row, s] += p; sq[row, s] += p * p; eps[row, s] += e; n[row, s]++
    wins[row, s] += p * e
  }
}
END {
  print "| row | seeds | seen | new_demo | new_map |"
  print "|---|---|---|---|---|"
  for (r = 1; r <= rows; r++) {
    row = order[r]; line = "| " row " | " runs[row]
    for (k = 1; k <= 3; k++) {
      s = names[k]; m = n[row, s]
      if (m == 0) { line = line " | –"; continue }
      mean = sum[row, s] / m
      var = m > 1 ? (sq[row, s] - m * mean * mean) / (m - 1) : 0
      if (var < 0) var = 0
      se_s = sqrt(var / m)
      pooled = wins[row, s] / eps[row, s]
      se_b = sqrt(pooled * (1 - pooled) / eps[row, s])
      se = se_s > se_b ? se_s : se_b
      line = line sprintf(" | %.3f ± %.3f (s %.3f, b %.3f)", mean, se, se_s, se_b)
    }
    print line " |"
  }
}
