#include <string.h>

#include "check.h"

namespace check {

namespace {
struct Entry {
  const char* name;
  TestFn fn;
};
Entry g_tests[128];
int g_count = 0;
bool g_failed = false;
const char* g_current = "";
}  // namespace

Registrar::Registrar(const char* name, TestFn fn) {
  if (g_count < 128) g_tests[g_count++] = Entry{name, fn};
}

void fail(const char* file, int line, const char* what) {
  printf("FAIL %s: %s:%d: %s\n", g_current, file, line, what);
  g_failed = true;
}

void fail_values(const char* file, int line, const char* what, long long a, long long b) {
  printf("FAIL %s: %s:%d: %s (%lld != %lld)\n", g_current, file, line, what, a, b);
  g_failed = true;
}

int run_all() {
  int failures = 0;
  for (int i = 0; i < g_count; ++i) {
    g_current = g_tests[i].name;
    g_failed = false;
    g_tests[i].fn();
    if (g_failed) ++failures;
    else printf("PASS %s\n", g_current);
  }
  printf("SUMMARY %d tests, %d failed\n", g_count, failures);
  return failures ? 1 : 0;
}

}  // namespace check

int main() { return check::run_all(); }
