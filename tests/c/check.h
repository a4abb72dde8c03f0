/* check.h: what the C test drivers (psvm_check.c, world_check.c) share: a usage error that ends
 * the driver with exit status 2, and reading a whole file. Each driver defines CHECK_NAME, its
 * name in messages, before including this. */
#ifndef PS_CHECK_H
#define PS_CHECK_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

static void die(const char *what)
{
    fprintf(stderr, "%s: %s\n", CHECK_NAME, what);
    exit(2);
}

/* The file at path, whole, in memory from alloc (the driver's own: it frees it as it frees the
 * rest), one byte more than its length so an empty file has an address too. */
static uint8_t *read_file(const char *path, uint32_t *len, void *(*alloc)(size_t))
{
    FILE *f = fopen(path, "rb");
    uint8_t *buf;
    long n;
    if (!f) die("cannot open the program");
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0) die("cannot size the program");
    rewind(f);
    buf = (uint8_t *)alloc((size_t)n + 1);
    if (!buf) die("out of memory");
    if (n && fread(buf, 1, (size_t)n, f) != (size_t)n) die("cannot read the program");
    fclose(f);
    *len = (uint32_t)n;
    return buf;
}

#endif
