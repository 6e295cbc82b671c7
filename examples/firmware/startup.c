/* Cortex-M4F start-up for the firmware example: vector table, reset (copy .data, zero .bss, run
 * the constructors, enable the FPU), and fault handlers that report through semihosting. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
extern void (*__init_array_start[])(void);
extern void (*__init_array_end[])(void);
int main(void);

void Reset_Handler(void) __attribute__((noreturn));
void Fault_Handler(void) __attribute__((noreturn));

typedef struct vector_table {
  uint32_t* initial_sp;
  void (*handlers[15])(void);
} vector_table;

__attribute__((section(".isr_vector"), used)) const vector_table g_vectors = {
    &_estack,
    {
        Reset_Handler, /* Reset */
        Fault_Handler, /* NMI */
        Fault_Handler, /* HardFault */
        Fault_Handler, /* MemManage */
        Fault_Handler, /* BusFault */
        Fault_Handler, /* UsageFault */
        0, 0, 0, 0,    /* reserved */
        Fault_Handler, /* SVCall */
        Fault_Handler, /* DebugMonitor */
        0,             /* reserved */
        Fault_Handler, /* PendSV */
        Fault_Handler, /* SysTick */
    }};

void Fault_Handler(void) {
  semihost_write("FAULT\n");
  semihost_exit(0);
}

void Reset_Handler(void) {
  uint32_t* src = &_sidata;
  for (uint32_t* dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0u;
  /* CPACR: full access to CP10 and CP11 (the single-precision FPU) before any float code. */
  volatile uint32_t* const cpacr = (volatile uint32_t*)0xE000ED88u;
  *cpacr |= (0xFu << 20);
  __asm__ volatile("dsb\n\tisb" ::: "memory");
  for (void (**f)(void) = __init_array_start; f < __init_array_end; ++f) (*f)();
  semihost_exit(main() == 0);
}
