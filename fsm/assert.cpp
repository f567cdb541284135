#include "fsm/assert.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace pcnl::fsm {

namespace {

void default_handler(const char* module, int id) { std::fprintf(stderr, "pcnl: fatal: assertion %s:%d failed\n", module, id); }

std::atomic<FatalHandler> g_handler{&default_handler};

}  // namespace

FatalHandler set_fatal_handler(FatalHandler h) noexcept { return g_handler.exchange(h ? h : &default_handler); }

void fatal(const char* module, int id) noexcept {
  g_handler.load()(module, id);
  std::abort();  // a handler that returns is itself a programming error
}

}  // namespace pcnl::fsm
