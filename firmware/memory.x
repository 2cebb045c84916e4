/* QEMU mps2-an500 (Cortex-M7): 4 MB SSRAM1 for code at 0, 4 MB SSRAM2/3 for data */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
