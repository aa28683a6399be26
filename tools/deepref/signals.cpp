#include "tools/deepref/signals.h"

#include <signal.h>
#include <unistd.h>

#include <cstring>

#include "common/atomic_file.h"

namespace deepref::cli {

namespace {

/// Writes one line to stderr with async-signal-safe calls only.
void say(const char* text) {
  const size_t n = std::strlen(text);
  if (write(STDERR_FILENO, text, n) < 0) return;
}

void onTerminatingSignal(int sig) {
  removeTemporariesOnSignal();
  if (sig == SIGINT) say("deepref: error: interrupted (SIGINT); no output written\n");
  else if (sig == SIGTERM) say("deepref: error: terminated (SIGTERM); no output written\n");
  else say("deepref: error: hung up (SIGHUP); no output written\n");
  _exit(128 + sig);
}

void onAbort(int) {
  removeTemporariesOnSignal();
  signal(SIGABRT, SIG_DFL);  // the default action (core, status 134) as if we had not been here
  raise(SIGABRT);
}

}  // namespace

void installSignalHandlers() {
  struct sigaction action;
  std::memset(&action, 0, sizeof action);
  sigemptyset(&action.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGABRT}) sigaddset(&action.sa_mask, s);  // one handler at a time
  action.sa_handler = onTerminatingSignal;
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &action, nullptr);
  action.sa_handler = onAbort;
  sigaction(SIGABRT, &action, nullptr);
}

}  // namespace deepref::cli
