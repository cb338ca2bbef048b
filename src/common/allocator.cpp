#include "common/allocator.hpp"

#include <malloc.h>

namespace lidvel {

void KeepLargeAllocations() {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);   // blocks up to 256 MiB come from the heap...
  mallopt(M_TRIM_THRESHOLD, 512 << 20);   // ... and stay there when freed
}

}  // namespace lidvel
