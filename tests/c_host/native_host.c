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
    const char *mode = "single";
    int steps = 30;
    double h = 1.0;
    if (argc < 3) {
        fprintf(stderr, "usage: native_host LIBRARY GUID [-m single|reload|state|handles] "
                        "[-n STEPS] [-H STEP] [-s T:VR=VALUE]... [-o VR,...]\n");
        return 1;
    }
    const char *library = argv[1];
    g_guid = argv[2];
    for (int i = 3; i + 1 < argc; i += 2) {
        const char *opt = argv[i], *arg = argv[i + 1];
        if (strcmp(opt, "-m") == 0) mode = arg;
        else if (strcmp(opt, "-n") == 0) steps = atoi(arg);
        else if (strcmp(opt, "-H") == 0) h = atof(arg);
        else if ((strcmp(opt, "-s") == 0 && parse_setting(arg)) ||
                 (strcmp(opt, "-o") == 0 && parse_outputs(arg))) {
            fprintf(stderr, "bad %s %s\n", opt, arg);
            return 1;
        }
    }
    int rc = run_mode(library, mode, steps, h);
    if (rc < 0) {
        fprintf(stderr, "unknown mode %s\n", mode);
        return 1;
    }
    if (rc == 0) printf("done\n");
    fflush(stdout);
    return rc;
}
