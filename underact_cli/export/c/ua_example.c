/* ua_example.c: runs one exported controller on measurements read from standard input.
 *
 *   cc -std=c99 -O2 *.c -lm -o ua_example
 *   ./ua_example no < measurements.txt
 *
 * Each input line is one sample, "k y_1 ... y_NX" (the measured state at t = k T_S, SI units);
 * each output line is that sample's input "u_1 ... u_NU" (%.17g). The first error ends the run
 * with a message on standard error and exit status 1.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ua_controller.h"

typedef int (*ua_step)(ua_state *, int, const double *, double *);

static ua_step step_named(const char *name)
{
    if (strcmp(name, "ff") == 0)
        return ua_ff_step;
    if (strcmp(name, "el") == 0)
        return ua_el_step;
    if (strcmp(name, "no") == 0)
        return ua_no_step;
    return NULL;
}

/* k and the NX numbers of one line; 0 unless the line holds exactly those */
static int parse_line(char *text, int *k, double y[UA_NX])
{
    char *end;
    long value = strtol(text, &end, 10);
    int i;
    if (end == text || value < 0 || value > 2147483647L)
        return 0;
    *k = (int)value;
    for (i = 0; i < UA_NX; ++i) {
        text = end;
        y[i] = strtod(text, &end);
        if (end == text)
            return 0;
    }
    while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n')
        ++end;
    return *end == '\0';
}

int main(int argc, char **argv)
{
    static char text[64 * (UA_NX + 1) + 2];
    ua_state state;
    ua_step step;
    double y[UA_NX], u[UA_NU];
    int k, i, rc;
    long line = 0;
    if (argc != 2 || (step = step_named(argv[1])) == NULL) {
        fprintf(stderr, "usage: %s ff|el|no < measurements (lines 'k y_1 ... y_%d')\n", argv[0], UA_NX);
        return 2;
    }
    ua_init(&state);
    while (fgets(text, sizeof text, stdin) != NULL) {
        ++line;
        if (strchr(text, '\n') == NULL && !feof(stdin)) {
            fprintf(stderr, "%s: line %ld: longer than %d characters\n", argv[0], line, (int)sizeof text - 2);
            return 1;
        }
        if (!parse_line(text, &k, y)) {
            fprintf(stderr, "%s: line %ld: expected k and %d numbers\n", argv[0], line, UA_NX);
            return 1;
        }
        rc = step(&state, k, y, u);
        if (rc != UA_OK) {
            fprintf(stderr, "%s: line %ld, sample %d: %s\n", argv[0], line, k, ua_error_text(rc));
            return 1;
        }
        for (i = 0; i < UA_NU; ++i)
            printf(i + 1 < UA_NU ? "%.17g " : "%.17g\n", u[i]);
    }
    return 0;
}
