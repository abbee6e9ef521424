// Linked into rayonet's executables in the sanitizer build (RAYONET_SANITIZE=ON). The
// sanitizer runtimes call these hooks at start-up, so the defaults hold however a program is
// started (ctest, by hand, from a script) without environment variables.

// PoCL and its LLVM keep compiler state alive until exit (seen with PoCL 3.1 / LLVM 15); those
// allocations are not rayonet's, and are the only leaks suppressed.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libpocl.so\n"
         "leak:libLLVM-15.so\n"
         "leak:libLLVM.so\n";
}

extern "C" const char* __ubsan_default_options() { return "print_stacktrace=1"; }
