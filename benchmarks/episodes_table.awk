# How an evaluation's episodes ended, per split, from `itorl eval --episodes-out FILE.csv`:
#
#   awk -f benchmarks/episodes_table.awk [-v bins=20,30,40] [-v near=1] FILE.csv [FILE.csv ...]
#
# Per split: episodes, success, failed (the env's word for it: the maze's and the table's
# `dead`, a crash), out of time (time_limit), ended otherwise, and
# for the failures the mean of `reached` (how far along its demo an episode got, 1 = its last
# step) and of `final_distance`, and the share that ended within `near` (default 1: two of the
# maze's goal radii) of the end of another training demo of their map, of those whose map has
# one (not new maps): a policy that heads for a goal it was trained to reach there. Then success by the demo's length T, in bins split at `bins` (T <= 20,
# 21-30, 31-40, > 40 by default). Several files pool their episodes (seeds of one row).
BEGIN {
  FS = ","
  if (bins == "") bins = "20,30,40"
  if (near == "") near = 1
  nb = split(bins, edge, ",")
}
FNR == 1 {
  split("", col)
  for (i = 1; i <= NF; ++i) col[$i] = i
  if (!("split" in col) || !("outcome" in col) || !("demo_steps" in col) || !("reached" in col) ||
      !("final_distance" in col)) {
    print FILENAME ": not an `itorl eval --episodes-out` file (its header: " $0 ")" > "/dev/stderr"
    bad = 1
    exit 1
  }
  next
}
NF == 0 || $col["split"] == "split" { next }  # a blank line; a header of files joined by cat
{
  s = $col["split"]
  if (!(s in n)) order[++splits] = s
  ++n[s]
  o = $col["outcome"]
  ++outcome[s, o]
  if (o != "success" && o != "time_limit" && o != "ended") ++failure[s]  # the env's failure word
  if (o != "success") {
    ++failed[s]
    reached[s] += $col["reached"]
    distance[s] += $col["final_distance"]
    # Ended within `near` of the end of another training demo of its map (empty cell: none).
    if (("other_end_distance" in col) && $col["other_end_distance"] != "") {
      ++compared[s]
      if ($col["other_end_distance"] + 0 < near + 0) ++near_other[s]
    }
  }
  t = $col["demo_steps"] + 0
  b = nb + 1
  for (k = 1; k <= nb; ++k)
    if (t <= edge[k] + 0) { b = k; break }
  ++in_bin[s, b]
  if (o == "success") ++won_bin[s, b]
}
function rate(a, m) { return m > 0 ? sprintf("%.2f", a / m) : "-" }
function cell(a, m) { return m > 0 ? sprintf("%.2f (%d)", a / m, m) : "- (0)" }
END {
  if (bad) exit 1
  if (splits == 0) {
    print "no episodes: give one or more `itorl eval --episodes-out` files" > "/dev/stderr"
    exit 1
  }
  printf "| split | episodes | success | failed | out of time | ended otherwise | failures: mean reached | failures: mean final distance | failures: ended within " near " of another demo's end |\n"
  printf "|---|---|---|---|---|---|---|---|---|\n"
  for (i = 1; i <= splits; ++i) {
    s = order[i]
    printf "| %s | %d | %s | %s | %s | %s | %s | %s | %s |\n", s, n[s],
           rate(outcome[s, "success"], n[s]), rate(failure[s], n[s]),
           rate(outcome[s, "time_limit"], n[s]), rate(outcome[s, "ended"], n[s]),
           rate(reached[s], failed[s]), rate(distance[s], failed[s]),
           cell(near_other[s], compared[s])
  }
  printf "\nsuccess (episodes) by the demo's length T:\n\n| split |"
  lo = 0
  for (k = 1; k <= nb; ++k) { printf " T %d-%d |", lo + 1, edge[k]; lo = edge[k] }
  printf " T > %d |\n|---|", edge[nb]
  for (k = 1; k <= nb + 1; ++k) printf "---|"
  printf "\n"
  for (i = 1; i <= splits; ++i) {
    s = order[i]
    printf "| %s |", s
    for (k = 1; k <= nb + 1; ++k) printf " %s |", cell(won_bin[s, k], in_bin[s, k])
    printf "\n"
  }
}
