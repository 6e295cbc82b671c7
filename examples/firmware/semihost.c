/* ARM semihosting over BKPT 0xAB (Thumb): r0 = operation, r1 = argument. */
#include "semihost.h"

#include <stdint.h>

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUNTIME_ERROR_UNKNOWN 0x20023

static int32_t semihost_call(int32_t op, const void* arg) {
  register int32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void semihost_write(const char* s) { (void)semihost_call(SYS_WRITE0, s); }

void semihost_exit(int ok) {
  /* On 32-bit ARM the reason code is passed in r1 itself. */
  const uintptr_t reason = ok ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUNTIME_ERROR_UNKNOWN;
  (void)semihost_call(SYS_EXIT, (const void*)reason);
  for (;;) {
  }
}
