/* QEMU mps2-an386: 4 MB ZBT SSRAM1 at 0 holds the image (as flash would); 4 MB of SSRAM2/3
   at 0x20000000 is RAM. The firmware reports what it uses of each. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
