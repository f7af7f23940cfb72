// ODE (Open Dynamics Engine 0.16, double precision) set-up shared by the dynamic tests: the
// library's one-time initialisation, its per-thread data, and the one process-wide lock.
//
// ODE's manual: dInitODE2 once before anything else, then dAllocateODEDataForThread on every
// thread that calls into ODE (collision and step data), dCleanupODEAllDataForThread when the
// thread is done. OdeThreadScope does the per-thread part (the first scope on a thread
// allocates, the thread's exit cleans up); the initialisation happens once, on first use.
//
// The lock: dWorldQuickStep reorders its constraint rows with ODE's single global random
// generator (dRandInt), so two worlds stepping at once on two threads would draw from one
// sequence in an order that depends on scheduling. Each world therefore keeps its own seed and
// steps under OdeLock: restore the world's seed, step, save the seed. A world's sequence of
// steps is then the same on any thread and under any load. World creation and destruction run
// under the same lock (they touch ODE's global bookkeeping). Each world also gets its own
// self-threaded step implementation (dynamic_grasp.cc): ODE's default one is shared by the
// process, and two worlds stepping at once trip its job-list assertion.
#pragma once

#include <ode/ode.h>

#include <mutex>

namespace capgrasp::ode {

// Initialises ODE (once per process) and this thread's ODE data (once per thread). Cheap to
// construct again on the same thread.
class OdeThreadScope {
 public:
  OdeThreadScope();
};

// The process-wide lock around ODE's global state (its random generator).
std::mutex& OdeLock();

// dWorldQuickStep with the world's own random sequence: *seed in, the generator's state out.
void QuickStep(dWorldID world, double step, unsigned long* seed);
// dWorldStep (ODE's exact Dantzig LCP: no random reordering, nothing global; no lock).
void ExactStep(dWorldID world, double step);

}  // namespace capgrasp::ode
