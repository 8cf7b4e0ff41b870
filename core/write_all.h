#pragma once
// The one loop that writes a buffer to a file descriptor whole, for the writers that hold one
// open themselves (AtomicFile, the TensorBoard EventWriter).

#include <cstddef>
#include <string>

namespace itorl::core {

/// Writes all `size` bytes to the open file `fd`, again after a signal (EINTR) or a short
/// write; a failure is an Error naming `path` and the cause (write_error: a full disk, the
/// file-size limit, an I/O error).
void write_all(int fd, const void* data, size_t size, const std::string& path);

}  // namespace itorl::core
