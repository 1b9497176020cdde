// The one thread helper of the library, the tool and the robot experiment.
#pragma once

#include <cstddef>
#include <functional>

namespace ilc {

/// The default number of worker threads: std::thread::hardware_concurrency() clamped to 1..8.
unsigned default_threads();

/// Runs f(i) for every i in 0..count-1 on up to `threads` threads (0: default_threads(); never
/// more threads than items; count 1 or threads 1 run on the calling thread). Every index runs
/// even when some throw; afterwards the exception of the smallest index that threw is rethrown,
/// so that messages do not depend on scheduling. f must be safe to call concurrently for
/// different i (writes to the caller's streams must be serialised by f).
/// @throws whatever f threw for the smallest failing index.
void parallel_for(std::size_t count, const std::function<void(std::size_t)>& f,
                  unsigned threads = 0);

}  // namespace ilc
