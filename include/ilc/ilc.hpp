// Umbrella header of the ilc library.
#pragma once

#include "ilc/algorithms.hpp"
#include "ilc/analysis.hpp"
#include "ilc/butterworth.hpp"
#include "ilc/design.hpp"
#include "ilc/excitation.hpp"
#include "ilc/identification.hpp"
#include "ilc/lifted.hpp"
#include "ilc/lq.hpp"
#include "ilc/noise.hpp"
#include "ilc/operators.hpp"
#include "ilc/paper.hpp"
#include "ilc/simulation.hpp"
#include "ilc/system.hpp"
#include "ilc/types.hpp"
