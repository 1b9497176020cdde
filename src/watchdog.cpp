#include "ilc/watchdog.hpp"

namespace ilc {

std::string_view to_string(WatchdogPolicy policy) {
  switch (policy) {
    case WatchdogPolicy::warn:
      return "warn";
    case WatchdogPolicy::refuse:
      return "refuse";
  }
  return "warn";
}

void WatchdogOptions::validate() const {
  require_at_least(after, "watchdog after", 1);
  require_non_negative(tolerance, "watchdog tolerance");
}

DivergenceWatchdog::DivergenceWatchdog(WatchdogOptions options) : options_(options) {
  options_.validate();
}

WatchdogVerdict DivergenceWatchdog::judge(const WatchdogState& state, double norm_2) const {
  require_non_negative(norm_2, "error norm |z|_2");
  WatchdogVerdict v;
  v.growth = state.last_norm_2 && norm_2 > (1.0 + options_.tolerance) * *state.last_norm_2;
  v.growth_count = v.growth ? state.growth + 1 : 0;
  v.diverging = v.growth_count >= options_.after;
  v.refuse = v.diverging && options_.policy == WatchdogPolicy::refuse;
  return v;
}

WatchdogVerdict DivergenceWatchdog::observe(WatchdogState& state, double norm_2) const {
  const WatchdogVerdict v = judge(state, norm_2);
  state.growth = v.growth_count;
  state.last_norm_2 = norm_2;
  return v;
}

}  // namespace ilc
