/* uart.c: the debug UART: text out, a byte at a time, waiting for UART_STATUS ready. */
#include "fw.h"

static void fw_putc(char c)
{
    while (!(PS_REG(PS_R_UART_STATUS) & 1u)) {
    }
    PS_REG(PS_R_UART_DATA) = (uint8_t)c;
}

void fw_puts(const char *s)
{
    while (*s) fw_putc(*s++);
}

void fw_putu(uint32_t v)
{
    char buf[11];
    int n = 0;
    do {
        buf[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    while (n) fw_putc(buf[--n]);
}
