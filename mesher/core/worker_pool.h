// The threads that parallel.h's loops run on: started once and kept, so that a loop costs a
// wake-up instead of starting and joining threads (about 80 microseconds for two threads on this
// project's 2-core machines, and a run makes about a thousand loops).
// TBB, which deal.II brings, is not used: the command-line tool does not load it, and here the
// executors are threads of their own, executor t on range t, exactly as before.
#pragma once

namespace labelmesh::internal {

// Calls job(context, executor) for every executor in [0, n) at once, each on its own thread: the
// caller is executor 0, kept workers are the others. Returns false without calling anything if
// the workers are busy (a loop inside a loop, or loops on two threads at once): the caller then
// starts threads of its own. A job must not throw on a worker; one thrown on the caller is passed
// on once the workers have finished.
bool run_on_workers(unsigned int n, void (*job)(void* context, unsigned int executor),
                    void* context);

} // namespace labelmesh::internal
