/*
 * native_host.c -- a minimal portable FMI 2.0 co-simulation host (tests).
 *
 * The same file builds for Linux (cc, dlopen) and for Windows
 * (zig cc -target x86_64-windows-gnu, LoadLibrary; run under wine64), so the
 * win64 binary of a native FMU can be compared with the linux64 one.
 *
 * usage: native_host LIBRARY GUID [-m single|reload|state|handles] [-n STEPS]
 *                    [-H STEP] [-s T:VR=VALUE]... [-o VR[,VR...]]
 *   -m MODE        what runs (host_common.h, run_mode; single by default)
 *   -s T:VR=VALUE  set a variable before fmi2ExitInitializationMode (T = R, I, B)
 *   -o VR,...      Real outputs printed after every step
 * Output: "LOG <instance> <status> <category>: <message>",
 * "OUT <instance> <k> <t> <values...>" (%.17g), "unloaded: yes|no", "done".
 * Exit code: 0 done, 2 fmi2Instantiate returned NULL, 3 a call failed,
 * 1 usage or load error.
 */

#include "host_common.h"

int main(int argc, char **argv)
{
    return host_main(argc, argv, "native_host LIBRARY GUID [-m single|reload|state|handles] "
                     "[-n STEPS] [-H STEP] [-s T:VR=VALUE]... [-o VR,...]", run_mode);
}
