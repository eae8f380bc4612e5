/* Bare-metal layout of the emulated Cortex-M7 image (tsa_topp.online.firmware): code and tables in
 * flash, the plan and the stack in RAM. No start-up code: the emulator loads every section where it
 * runs and calls the harness's functions directly. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 256K
}
SECTIONS
{
    .text : { *(.text*) } > FLASH
    .rodata : { *(.rodata*) } > FLASH
    .data : { *(.data*) } > RAM AT > FLASH
    .bss : { *(.bss*) *(COMMON) } > RAM
}
