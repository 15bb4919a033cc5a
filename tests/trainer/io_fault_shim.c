// An LD_PRELOAD shim for tests/trainer/test_io_faults.cpp: makes write, fsync or rename fail on
// the files whose path contains a substring, as a full disk (ENOSPC) or a failing one (EIO)
// would. For tests/trainer/test_sigkill.cpp it stops the process instead (SIGSTOP) inside the
// call, so that the test's SIGKILL lands exactly there. Controlled by environment variables,
// read once when the library loads:
//
//   FORMATION_FAULT_PATH_SUBSTR  only paths containing this; unset or empty: the shim is inert
//   FORMATION_FAULT_OP           write | fsync | rename
//   FORMATION_FAULT_ERRNO        ENOSPC | EIO
//   FORMATION_FAULT_AFTER        matching calls that succeed before the faults start (default 0)
//   FORMATION_FAULT_ACTION       fail (default): every later matching call fails with the errno;
//                                stop: the first faulted call stops the process, a write after
//                                writing half its bytes, fsync and rename before they run
//
// write and fsync match on descriptors opened (open, openat, creat) with a matching path;
// rename matches when either path matches. Only calls through the dynamic symbol table are seen:
// glibc's own calls (stdio's buffered writes) bypass the shim.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

enum fault_op { op_none, op_write, op_fsync, op_rename };

enum { kMaxTrackedFd = 4096 };

static const char* g_substr = NULL;
static enum fault_op g_op = op_none;
static int g_errno = EIO;
static long g_after = 0;
static bool g_stop = false;
static atomic_long g_matching_calls;
static atomic_bool g_tracked[kMaxTrackedFd];

__attribute__((constructor)) static void read_settings(void) {
  const char* substr = getenv("FORMATION_FAULT_PATH_SUBSTR");
  const char* op = getenv("FORMATION_FAULT_OP");
  const char* err = getenv("FORMATION_FAULT_ERRNO");
  const char* after = getenv("FORMATION_FAULT_AFTER");
  const char* action = getenv("FORMATION_FAULT_ACTION");
  if (substr == NULL || substr[0] == '\0' || op == NULL) return;
  // A copy: the program may change its environment later.
  g_substr = strdup(substr);
  if (strcmp(op, "write") == 0) g_op = op_write;
  if (strcmp(op, "fsync") == 0) g_op = op_fsync;
  if (strcmp(op, "rename") == 0) g_op = op_rename;
  if (err != NULL && strcmp(err, "ENOSPC") == 0) g_errno = ENOSPC;
  if (after != NULL) g_after = strtol(after, NULL, 10);
  if (action != NULL && strcmp(action, "stop") == 0) g_stop = true;
  if (g_op == op_none) fprintf(stderr, "io_fault_shim: unknown FORMATION_FAULT_OP '%s'\n", op);
  if (action != NULL && !g_stop && strcmp(action, "fail") != 0) {
    fprintf(stderr, "io_fault_shim: unknown FORMATION_FAULT_ACTION '%s'\n", action);
  }
}

static bool path_matches(const char* path) {
  return g_substr != NULL && path != NULL && strstr(path, g_substr) != NULL;
}

static void track(int fd, const char* path) {
  if (fd >= 0 && fd < kMaxTrackedFd) atomic_store(&g_tracked[fd], path_matches(path));
}

static bool fd_matches(int fd) {
  return fd >= 0 && fd < kMaxTrackedFd && atomic_load(&g_tracked[fd]);
}

// A matching call of the faulted op, once the first `after` have passed.
static bool faulted(enum fault_op op, bool matches) {
  return op == g_op && matches && atomic_fetch_add(&g_matching_calls, 1) >= g_after;
}

// True (and errno set) when the call must fail.
static bool inject(enum fault_op op, bool matches) {
  if (g_stop || !faulted(op, matches)) return false;
  errno = g_errno;
  return true;
}

// True for the one call the process stops in (SIGSTOP stops every thread; a SIGCONT would let
// the call go on).
static bool stop_here(enum fault_op op, bool matches) {
  static atomic_bool stopped;
  return g_stop && faulted(op, matches) && !atomic_exchange(&stopped, true);
}

static void* next(const char* name) { return dlsym(RTLD_NEXT, name); }

// The mode argument exists only when the flags create a file.
static mode_t mode_of(int flags, va_list ap) {
  return (flags & O_CREAT) != 0 || (flags & O_TMPFILE) == O_TMPFILE ? (mode_t)va_arg(ap, int) : 0;
}

#define OPEN_LIKE(name)                                                   \
  int name(const char* path, int flags, ...) {                            \
    static int (*real)(const char*, int, ...) = NULL;                     \
    if (real == NULL) real = (int (*)(const char*, int, ...))next(#name); \
    va_list ap;                                                           \
    va_start(ap, flags);                                                  \
    const mode_t mode = mode_of(flags, ap);                               \
    va_end(ap);                                                           \
    const int fd = real(path, flags, mode);                               \
    track(fd, path);                                                      \
    return fd;                                                            \
  }
OPEN_LIKE(open)
OPEN_LIKE(open64)

#define OPENAT_LIKE(name)                                                      \
  int name(int dirfd, const char* path, int flags, ...) {                      \
    static int (*real)(int, const char*, int, ...) = NULL;                     \
    if (real == NULL) real = (int (*)(int, const char*, int, ...))next(#name); \
    va_list ap;                                                                \
    va_start(ap, flags);                                                       \
    const mode_t mode = mode_of(flags, ap);                                    \
    va_end(ap);                                                                \
    const int fd = real(dirfd, path, flags, mode);                             \
    track(fd, path);                                                           \
    return fd;                                                                 \
  }
OPENAT_LIKE(openat)
OPENAT_LIKE(openat64)

#define CREAT_LIKE(name)                                                \
  int name(const char* path, mode_t mode) {                             \
    static int (*real)(const char*, mode_t) = NULL;                     \
    if (real == NULL) real = (int (*)(const char*, mode_t))next(#name); \
    const int fd = real(path, mode);                                    \
    track(fd, path);                                                    \
    return fd;                                                          \
  }
CREAT_LIKE(creat)
CREAT_LIKE(creat64)

// What _FORTIFY_SOURCE turns open(path, flags) without a mode into.
#define OPEN2_LIKE(name)                                             \
  int name(const char* path, int flags) {                            \
    static int (*real)(const char*, int) = NULL;                     \
    if (real == NULL) real = (int (*)(const char*, int))next(#name); \
    const int fd = real(path, flags);                                \
    track(fd, path);                                                 \
    return fd;                                                       \
  }
OPEN2_LIKE(__open_2)
OPEN2_LIKE(__open64_2)

int close(int fd) {
  static int (*real)(int) = NULL;
  if (real == NULL) real = (int (*)(int))next("close");
  if (fd >= 0 && fd < kMaxTrackedFd) atomic_store(&g_tracked[fd], false);
  return real(fd);
}

ssize_t write(int fd, const void* buf, size_t n) {
  static ssize_t (*real)(int, const void*, size_t) = NULL;
  if (real == NULL) real = (ssize_t(*)(int, const void*, size_t))next("write");
  if (inject(op_write, fd_matches(fd))) return -1;
  if (stop_here(op_write, fd_matches(fd))) {
    // Half the bytes reach the file first: a torn write, as a kill between two pages leaves.
    if (n >= 2) {
      const ssize_t written = real(fd, buf, n / 2);
      raise(SIGSTOP);
      return written;
    }
    raise(SIGSTOP);
  }
  return real(fd, buf, n);
}

int fsync(int fd) {
  static int (*real)(int) = NULL;
  if (real == NULL) real = (int (*)(int))next("fsync");
  if (inject(op_fsync, fd_matches(fd))) return -1;
  if (stop_here(op_fsync, fd_matches(fd))) raise(SIGSTOP);
  return real(fd);
}

int rename(const char* from, const char* to) {
  static int (*real)(const char*, const char*) = NULL;
  if (real == NULL) real = (int (*)(const char*, const char*))next("rename");
  const bool matches = path_matches(from) || path_matches(to);
  if (inject(op_rename, matches)) return -1;
  if (stop_here(op_rename, matches)) raise(SIGSTOP);
  return real(from, to);
}
