/*
 * fmi_host.c -- a minimal FMI 2.0 co-simulation host written in C (tests).
 *
 * No Python in this process: it dlopens an extracted FMU's linux64 binary,
 * logs with printf, and drives it.
 *
 * usage: fmi_host LIBRARY UNZIPDIR GUID [-m MODE] [-n STEPS] [-H STEP]
 *                 [-s T:VR=VALUE]... [-o VR[,VR...]]
 *   -m single, reload, state or handles: host_common.h (run_mode);
 *      stale   instances A and B; A freed, the library reloaded, then calls
 *              with A (freed), an unknown handle and NULL; B freed
 *   -s T:VR=VALUE  set a variable in initialization mode, T = R, I or B
 *   -o VR,...      Real outputs printed after every step
 * Output lines: "LOG <instance> <status> <category>: <message>",
 * "OUT <instance> <k> <t> <values...>" (%.17g), "unloaded: yes|no",
 * "status <call> = <int>", "fmi2Instantiate = NULL", "done".
 * Exit code: 0 done, 2 fmi2Instantiate returned NULL, 3 a call failed,
 * 1 usage or dlopen error.
 */

#define _GNU_SOURCE
#include <unistd.h>

#include "host_common.h"

static int run_stale(const char *path, double h)
{
    Api api;
    if (load(&api, path)) return 1;
    int dummy;
    /* before any instance: refused, no logger known */
    printf("status fmi2DoStep(unknown, no instance yet) = %d\n",
           (int)api.DoStep((fmi2Component)&dummy, 0.0, h, fmi2True));
    fmi2Component a = instantiate(&api, "A");
    fmi2Component b = instantiate(&api, "B");
    if (!a || !b) return 2;
    if (initialise(&api, a) || initialise(&api, b)) return 3;
    api.FreeInstance(a);
    if (reload(&api, path)) return 1;
    printf("status fmi2DoStep(freed A) = %d\n", (int)api.DoStep(a, 0.0, h, fmi2True));
    printf("status fmi2DoStep(unknown) = %d\n",
           (int)api.DoStep((fmi2Component)&dummy, 0.0, h, fmi2True));
    printf("status fmi2DoStep(NULL) = %d\n", (int)api.DoStep(NULL, 0.0, h, fmi2True));
    api.FreeInstance(a); /* double free: logged, harmless */
    printf("status fmi2DoStep(B) = %d\n", (int)api.DoStep(b, 0.0, h, fmi2True));
    api.FreeInstance(b);
    CLOSE(api.lib);
    return 0;
}

int main(int argc, char **argv)
{
    const char *mode = "single";
    int steps = 30;
    double h = 1.0;
    int opt;
    while ((opt = getopt(argc, argv, "m:n:H:s:o:")) != -1) {
        switch (opt) {
        case 'm': mode = optarg; break;
        case 'n': steps = atoi(optarg); break;
        case 'H': h = atof(optarg); break;
        case 's':
            if (parse_setting(optarg)) {
                fprintf(stderr, "bad -s %s\n", optarg);
                return 1;
            }
            break;
        case 'o':
            if (parse_outputs(optarg)) {
                fprintf(stderr, "bad -o %s\n", optarg);
                return 1;
            }
            break;
        default: return 1;
        }
    }
    if (argc - optind != 3 || steps < 0 || steps > 100000 || !(h > 0.0)) {
        fprintf(stderr, "usage: fmi_host LIBRARY UNZIPDIR GUID "
                        "[-m single|reload|state|handles|stale] [-n STEPS] [-H STEP] "
                        "[-s T:VR=VALUE]... [-o VR,...]\n");
        return 1;
    }
    const char *library = argv[optind], *unzipdir = argv[optind + 1];
    g_token = argv[optind + 2];
    static char uri[8192]; /* file:// URI, percent-encoded */
    size_t n = (size_t)snprintf(uri, sizeof uri, "file://");
    for (const char *p = unzipdir; *p && n + 16 < sizeof uri; p++) {
        unsigned char ch = (unsigned char)*p;
        if (strchr("/-._~", ch) || (ch >= '0' && ch <= '9') || ((ch | 32) >= 'a' && (ch | 32) <= 'z'))
            uri[n++] = (char)ch;
        else
            n += (size_t)snprintf(uri + n, sizeof uri - n, "%%%02X", ch);
    }
    snprintf(uri + n, sizeof uri - n, "/resources");
    g_resources_uri = uri;

    return host_exit(strcmp(mode, "stale") == 0 ? run_stale(library, h)
                                                : run_mode(library, mode, steps, h), mode);
}
