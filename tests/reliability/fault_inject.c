/* A test-only LD_PRELOAD library: fault injection for the renames that put files in place.
 *
 * It counts the calls to rename(), renameat() and renameat2() and, at the call numbered
 * LIMO_FAULT_AT (1 = the first), acts as LIMO_FAULT_ACTION says:
 *   kill  the process is killed with SIGKILL before the rename happens (a crash or power cut
 *         between two steps of a save),
 *   fail  the rename fails with EIO (LIMO_FAULT_COUNT calls in a row, default 1).
 * Without LIMO_FAULT_AT every call passes through unchanged. Used by
 * tests/reliability/daemon_attack_test.cc. */

#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static atomic_long calls;

/* The next definition of `name` (glibc's), as a function pointer. dlsym() returns an object
 * pointer; POSIX guarantees the conversion, ISO C does not, hence the copy. */
static void* Next(const char* name) { return dlsym(RTLD_NEXT, name); }
#define LIMO_NEXT(type, name, var) \
  type var;                        \
  do {                             \
    void* p = Next(name);          \
    memcpy(&var, &p, sizeof(var)); \
  } while (0)

/* 0: pass the call through; -1: the call must fail with EIO. Kills for "kill". */
static int Fault(void) {
  const char* at = getenv("LIMO_FAULT_AT");
  if (at == NULL) return 0;
  const long n = atomic_fetch_add(&calls, 1) + 1;
  const long first = atol(at);
  const char* count_text = getenv("LIMO_FAULT_COUNT");
  const long count = count_text != NULL ? atol(count_text) : 1;
  if (n < first || n >= first + count) return 0;
  const char* action = getenv("LIMO_FAULT_ACTION");
  if (action != NULL && strcmp(action, "kill") == 0) {
    static const char text[] = "fault_inject: SIGKILL before a rename\n";
    (void)!write(2, text, sizeof(text) - 1);
    kill(getpid(), SIGKILL);
  }
  return -1;
}

int rename(const char* from, const char* to) {
  if (Fault() != 0) {
    errno = EIO;
    return -1;
  }
  typedef int (*RenameFn)(const char*, const char*);
  LIMO_NEXT(RenameFn, "rename", next);
  return next(from, to);
}

int renameat(int from_dir, const char* from, int to_dir, const char* to) {
  if (Fault() != 0) {
    errno = EIO;
    return -1;
  }
  typedef int (*RenameAtFn)(int, const char*, int, const char*);
  LIMO_NEXT(RenameAtFn, "renameat", next);
  return next(from_dir, from, to_dir, to);
}

int renameat2(int from_dir, const char* from, int to_dir, const char* to, unsigned int flags) {
  if (Fault() != 0) {
    errno = EIO;
    return -1;
  }
  typedef int (*RenameAt2Fn)(int, const char*, int, const char*, unsigned int);
  LIMO_NEXT(RenameAt2Fn, "renameat2", next);
  return next(from_dir, from, to_dir, to, flags);
}
