#pragma once
// Keeps freed large blocks in the heap for reuse. glibc serves every allocation above 128 KiB
// (an image, a depth map, a pyramid level) with a fresh mmap and returns it on free, so each
// frame pays the page faults of all its buffers again — under a virtual machine that was ~10×
// the cost of the work itself (the camera ego-motion stage: 38 ms → 8 ms). Call once at start-up.
namespace lidvel {
void KeepLargeAllocations();
}
