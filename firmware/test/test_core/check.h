// A minimal test harness: the tests must build with nothing but g++ (and under PlatformIO's
// native env through test_custom_runner.py, which reads the PASS/FAIL lines printed here).
#pragma once
#include <stdint.h>
#include <stdio.h>

namespace check {

typedef void (*TestFn)();
struct Registrar {
  Registrar(const char* name, TestFn fn);
};
void fail(const char* file, int line, const char* what);
void fail_values(const char* file, int line, const char* what, long long a, long long b);
int run_all();

}  // namespace check

#define TEST(name)                                                    \
  static void test_##name();                                          \
  static check::Registrar registrar_##name(#name, &test_##name);      \
  static void test_##name()

#define CHECK(cond)                                                   \
  do {                                                                \
    if (!(cond)) {                                                    \
      check::fail(__FILE__, __LINE__, #cond);                         \
      return;                                                         \
    }                                                                 \
  } while (0)

#define CHECK_EQ(a, b)                                                          \
  do {                                                                          \
    long long va_ = (long long)(a), vb_ = (long long)(b);                       \
    if (va_ != vb_) {                                                           \
      check::fail_values(__FILE__, __LINE__, #a " == " #b, va_, vb_);           \
      return;                                                                   \
    }                                                                           \
  } while (0)
