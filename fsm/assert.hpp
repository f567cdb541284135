// Numbered assertions for programming errors (QP's Q_ASSERT_ID habit). Every failed check goes
// to one [[noreturn]] handler, which the controller sets to command zero force, stop the arm,
// log and exit. The default handler prints the module and id and aborts.
#pragma once

namespace pcnl::fsm {

using FatalHandler = void (*)(const char* module, int id);

/// Installs the handler every failed PCNL_ASSERT_ID reaches; it must not return (if it does,
/// the process aborts). Returns the previous handler.
FatalHandler set_fatal_handler(FatalHandler h) noexcept;

[[noreturn]] void fatal(const char* module, int id) noexcept;

}  // namespace pcnl::fsm

#define PCNL_ASSERT_ID(module, id, cond) ((cond) ? static_cast<void>(0) : ::pcnl::fsm::fatal((module), (id)))
