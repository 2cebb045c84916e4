/* Start-up for the Cortex-M7 in QEMU mps2-an500: the vector table, then the FPU turned on
 * (the code is built for hard float) and newlib's crt0 (`_start`: .bss, heap, main, exit). */
#include <stdint.h>

extern uint32_t __stack_top;
extern void _start(void);

void Reset_Handler(void) {
    /* CPACR: full access to the coprocessors CP10 and CP11 (the FPU) */
    *(volatile uint32_t *)0xE000ED88 |= 0xFu << 20;
    __asm volatile("dsb\n\tisb");
    _start();
    for (;;) {
    }
}

static void Fault_Handler(void) {
    /* semihosting SYS_EXIT with ADP_Stopped_RunTimeError: QEMU exits with a failure status */
    register uint32_t op __asm("r0") = 0x18;
    register uint32_t arg __asm("r1") = 0x20023;
    __asm volatile("bkpt 0xab" : : "r"(op), "r"(arg));
    for (;;) {
    }
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(&__stack_top), Reset_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, Fault_Handler, Fault_Handler, 0, 0, 0, 0, Fault_Handler, Fault_Handler, 0,
    Fault_Handler, Fault_Handler,
};
