#pragma once
// SIGINT / SIGTERM end a process's main loop cleanly; nothing else is done in the handler.
#include <atomic>

namespace tribo {

void install_stop_handlers();
bool stop_requested() noexcept;
void request_stop() noexcept;

}  // namespace tribo
