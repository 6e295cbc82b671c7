/* Minimal ARM semihosting (the debugger's or QEMU's console and exit), no C library needed. */
#ifndef RINGLEADER_FIRMWARE_SEMIHOST_H
#define RINGLEADER_FIRMWARE_SEMIHOST_H

void semihost_write(const char* s);            /* SYS_WRITE0: a NUL-terminated string */
void semihost_exit(int ok) __attribute__((noreturn)); /* SYS_EXIT: QEMU exits 0 if ok, else 1 */

#endif
