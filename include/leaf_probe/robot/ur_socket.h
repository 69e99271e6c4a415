// Socket writing shared by the UR driver and the fake UR controller (both speak the controller's TCP ports).
#pragma once

#include <cstddef>

namespace leaf_probe {
namespace ur {

/// Sends all `size` bytes of `data` on the socket `fd` (retrying on EINTR, never raising SIGPIPE); false when the
/// connection fails or closes first.
bool sendAll(int fd, const void* data, size_t size);

}  // namespace ur
}  // namespace leaf_probe
