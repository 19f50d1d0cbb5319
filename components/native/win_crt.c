/*
 * win_crt.c -- the few pieces of mingw-w64's static C runtime that the win64
 * binaries need when they link only the Universal C runtime's import
 * libraries (zig cc -nostdlib, components/native/toolchain.py).
 *
 * Why: zig builds mingw's whole static runtime (libmingw32, libmingwex and
 * friends) the first time it links for x86_64-windows-gnu, which takes about
 * two minutes on a new machine; linked against the UCRT import libraries
 * alone, a binary builds in two seconds.  What the static runtime would have
 * added, and this file adds instead:
 *
 * - the entry points: DllMainCRTStartup (nothing to initialise: the models
 *   have no constructors, TLS or atexit handlers, and ucrtbase.dll
 *   initialises itself) and, for the test host (-DWIN_CRT_EXE),
 *   mainCRTStartup with UCRT's argc/argv;
 * - the printf and scanf family, which UCRT exports only as __stdio_common_v*
 *   (mingw's headers declare the C names; options 2 =
 *   _CRT_INTERNAL_PRINTF_STANDARD_SNPRINTF_BEHAVIOR: C99 return values and
 *   truncation);
 * - __signbit (math.h's signbit) and ___chkstk_ms, the stack probe of frames
 *   larger than a page (the routine of compiler-rt and libgcc).
 *
 * Not an FMU source: a host compiling the FMU's sources/ on Windows brings
 * its own C runtime.  Only the win64 build compiles this file.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

/* mingw's stdio.h declares UCRT's __stdio_common_vsprintf, _vfprintf and _vsscanf */
#define STANDARD 2ULL

int vsnprintf(char *buffer, size_t count, const char *format, va_list args)
{
    int n = __stdio_common_vsprintf(STANDARD, buffer, count, format, NULL, args);
    return n < 0 ? -1 : n;
}

int snprintf(char *buffer, size_t count, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = vsnprintf(buffer, count, format, args);
    va_end(args);
    return n;
}

int sprintf(char *buffer, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = vsnprintf(buffer, (size_t)-1 / 2, format, args);
    va_end(args);
    return n;
}

int vfprintf(FILE *stream, const char *format, va_list args)
{
    return __stdio_common_vfprintf(STANDARD, stream, format, NULL, args);
}

int fprintf(FILE *stream, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = vfprintf(stream, format, args);
    va_end(args);
    return n;
}

int printf(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = vfprintf(stdout, format, args);
    va_end(args);
    return n;
}

int sscanf(const char *text, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = __stdio_common_vsscanf(0ULL, text, (size_t)-1, format, NULL, args);
    va_end(args);
    return n;
}

int __signbit(double x);
int __signbit(double x) { return __builtin_signbit(x); }

#ifdef WIN_CRT_EXE
int main(int argc, char **argv);
int __cdecl _configure_narrow_argv(int mode);
int *__cdecl __p___argc(void);
char ***__cdecl __p___argv(void);
void __cdecl exit(int status);
void __main(void);
void __main(void) {} /* gcc's call for constructors at the start of main: there are none */
void __stdcall mainCRTStartup(void);
void __stdcall mainCRTStartup(void)
{
    _configure_narrow_argv(1); /* _crt_argv_unexpanded_arguments */
    exit(main(*__p___argc(), *__p___argv()));
}
#else
int __stdcall DllMainCRTStartup(void *instance, unsigned long reason, void *reserved);
int __stdcall DllMainCRTStartup(void *instance, unsigned long reason, void *reserved)
{
    (void)instance, (void)reason, (void)reserved;
    return 1;
}
#endif

/* rax = bytes of the frame; touches every page below the stack pointer, in order */
__asm__(".text\n"
        ".globl ___chkstk_ms\n"
        "___chkstk_ms:\n"
        "    pushq %rcx\n"
        "    pushq %rax\n"
        "    cmpq $0x1000, %rax\n"
        "    leaq 24(%rsp), %rcx\n"
        "    jb 1f\n"
        "2:\n"
        "    subq $0x1000, %rcx\n"
        "    testq %rcx, (%rcx)\n"
        "    subq $0x1000, %rax\n"
        "    cmpq $0x1000, %rax\n"
        "    ja 2b\n"
        "1:\n"
        "    subq %rax, %rcx\n"
        "    testq %rcx, (%rcx)\n"
        "    popq %rax\n"
        "    popq %rcx\n"
        "    ret\n");
