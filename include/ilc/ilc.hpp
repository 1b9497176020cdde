// Umbrella header of the ilc library.
#pragma once

#include "ilc/algorithms.hpp"
#include "ilc/axis.hpp"
#include "ilc/butterworth.hpp"
#include "ilc/design.hpp"
#include "ilc/lifted.hpp"
#include "ilc/limits.hpp"
#include "ilc/lq.hpp"
#include "ilc/noise.hpp"
#include "ilc/operators.hpp"
#include "ilc/paper.hpp"
#include "ilc/parallel.hpp"
#include "ilc/simulation.hpp"
#include "ilc/state_io.hpp"
#include "ilc/system.hpp"
#include "ilc/types.hpp"
#include "ilc/watchdog.hpp"
