#include "capgrasp/dynamics/ode_support.h"

#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp::ode {
namespace {

// ODE prints its messages and aborts on a debug message; a simulation problem must come back
// to the caller as a typed error instead.
void ThrowOdeMessage(int errnum, const char* msg, va_list ap) {
  char text[512];
  std::vsnprintf(text, sizeof text, msg, ap);
  throw Error(ErrorKind::kDevice, "ODE error " + std::to_string(errnum) + ": " + text);
}

// Messages (warnings) are dropped: every condition the dynamic test cares about is checked on
// its own state after each step.
void IgnoreOdeMessage(int, const char*, va_list) {}

struct ThreadData {
  ThreadData() {
    static const bool initialised = [] {
      dSetErrorHandler(ThrowOdeMessage);
      dSetDebugHandler(ThrowOdeMessage);
      dSetMessageHandler(IgnoreOdeMessage);
      return dInitODE2(0) != 0;
    }();
    CAPGRASP_CHECK(initialised, "dInitODE2 failed");
    CAPGRASP_CHECK(dAllocateODEDataForThread(dAllocateMaskAll) != 0,
                   "dAllocateODEDataForThread failed");
  }
  ~ThreadData() { dCleanupODEAllDataForThread(); }
};

}  // namespace

OdeThreadScope::OdeThreadScope() { thread_local ThreadData data; }

std::mutex& OdeLock() {
  static std::mutex lock;
  return lock;
}

void QuickStep(dWorldID world, double step, unsigned long* seed) {
  std::lock_guard<std::mutex> hold(OdeLock());
  dRandSetSeed(*seed);
  const int ok = dWorldQuickStep(world, step);
  *seed = dRandGetSeed();
  if (!ok) throw Error(ErrorKind::kDevice, "ODE: dWorldQuickStep ran out of memory");
}

void ExactStep(dWorldID world, double step) {
  if (!dWorldStep(world, step))
    throw Error(ErrorKind::kDevice, "ODE: dWorldStep ran out of memory");
}

}  // namespace capgrasp::ode
