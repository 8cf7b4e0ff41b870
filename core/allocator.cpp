#include "core/allocator.h"

#include <malloc.h>

#include <cstdlib>

namespace itorl::core {

void keep_freed_memory() {
  if (!std::getenv("MALLOC_TRIM_THRESHOLD_")) mallopt(M_TRIM_THRESHOLD, 1 << 30);
  if (!std::getenv("MALLOC_MMAP_THRESHOLD_")) mallopt(M_MMAP_THRESHOLD, 32 << 20);
}

}  // namespace itorl::core
