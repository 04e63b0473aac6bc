/**
 * @file dp_semihost.c
 * @brief ARM semihosting calls (ARM IHI 0059: "Semihosting for AArch32 and AArch64"), Thumb BKPT 0xAB form.
 */
#include "dp_semihost.h"

#define SYS_OPEN 0x01u
#define SYS_CLOSE 0x02u
#define SYS_WRITE0 0x04u
#define SYS_WRITE 0x05u
#define SYS_READ 0x06u
#define SYS_GET_CMDLINE 0x15u
#define SYS_EXIT 0x18u
#define SYS_EXIT_EXTENDED 0x20u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

/* r0 = operation, r1 = pointer to the parameter block (or a scalar); the result comes back in r0. */
static int32_t sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

static size_t sh_strlen(const char *s)
{
    size_t n = 0u;
    while (s[n] != '\0') {
        n++;
    }
    return n;
}

void dp_sh_puts(const char *s)
{
    (void)sh_call(SYS_WRITE0, s);
}

void dp_sh_putu(uint32_t v)
{
    char buf[11];
    size_t i = sizeof(buf) - 1u;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + (char)(v % 10u));
        v /= 10u;
    } while ((v != 0u) && (i > 0u));
    dp_sh_puts(&buf[i]);
}

int32_t dp_sh_open(const char *path, uint32_t mode)
{
    uint32_t blk[3];
    blk[0] = (uint32_t)(uintptr_t)path;
    blk[1] = mode;
    blk[2] = (uint32_t)sh_strlen(path);
    return sh_call(SYS_OPEN, blk);
}

int32_t dp_sh_read(int32_t fd, void *buf, size_t len)
{
    uint32_t blk[3];
    int32_t not_read;
    blk[0] = (uint32_t)fd;
    blk[1] = (uint32_t)(uintptr_t)buf;
    blk[2] = (uint32_t)len;
    /* SYS_READ returns the number of bytes NOT read. */
    not_read = sh_call(SYS_READ, blk);
    if ((not_read < 0) || ((uint32_t)not_read > (uint32_t)len)) {
        return -1;
    }
    return (int32_t)((uint32_t)len - (uint32_t)not_read);
}

int32_t dp_sh_write(int32_t fd, const void *buf, size_t len)
{
    uint32_t blk[3];
    blk[0] = (uint32_t)fd;
    blk[1] = (uint32_t)(uintptr_t)buf;
    blk[2] = (uint32_t)len;
    return (sh_call(SYS_WRITE, blk) == 0) ? 0 : -1;
}

void dp_sh_close(int32_t fd)
{
    uint32_t blk[1];
    blk[0] = (uint32_t)fd;
    (void)sh_call(SYS_CLOSE, blk);
}

int32_t dp_sh_cmdline(char *buf, size_t len)
{
    uint32_t blk[2];
    blk[0] = (uint32_t)(uintptr_t)buf;
    blk[1] = (uint32_t)len;
    if (sh_call(SYS_GET_CMDLINE, blk) != 0) {
        return -1;
    }
    return (int32_t)blk[1];
}

void dp_sh_exit(int32_t code)
{
    uint32_t blk[2];
    blk[0] = ADP_STOPPED_APPLICATION_EXIT;
    blk[1] = (uint32_t)code;
    (void)sh_call(SYS_EXIT_EXTENDED, blk);
    /* An emulator without SYS_EXIT_EXTENDED: plain SYS_EXIT (status 0 or 1 only). */
    (void)sh_call(SYS_EXIT, (const void *)(uintptr_t)((code == 0) ? ADP_STOPPED_APPLICATION_EXIT : 0x20024u));
    for (;;) {
    }
}
