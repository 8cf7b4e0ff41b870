#pragma once
// core::keep_freed_memory: glibc's malloc settings for training loops.

namespace itorl::core {

/// By default glibc's malloc returns freed memory at the top of its heap to the system, and
/// serves large blocks with fresh mmaps: an update that frees megabytes of activations then
/// page-faults them back in at the next one (measured: 22 % of a 1-process training's time in
/// the kernel, 13.6 against 23.2 updates/s). This keeps freed memory for reuse: the trim
/// threshold is raised to 1 GiB and the mmap threshold to 32 MiB (glibc's largest). Settings
/// given in the environment (MALLOC_TRIM_THRESHOLD_, MALLOC_MMAP_THRESHOLD_) are left alone.
/// The itorl executable and the benchmarks call it at start; a program embedding the trainer
/// may call it too.
void keep_freed_memory();

}  // namespace itorl::core
