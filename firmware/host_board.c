/*
 * The four board_* hooks of control_loop.c for a host (a PC), so the exported policy and
 * the control loop build and run without the robot: `python -m ddpg export CKPT --out DIR
 * --check` (or `make firmware`) compiles policy.c, control_loop.c and this file with
 * gcc -std=c99 -Wall -Wextra -pedantic -Werror and compares the results with the golden
 * model's actor, bit for bit.
 *
 *   host_check raw   stdin: lines of PECHAIN_OBS_SIZE raw observation values (integers);
 *                    stdout: the PECHAIN_ACTION_SIZE raw actions of pechain_policy_raw.
 *   host_check loop  runs pechain_run(): each tick reads PECHAIN_OBS_SIZE observation
 *                    values (C99 hexadecimal floats, e.g. 0x1.8p+1) and prints the four
 *                    servo rates (hexadecimal floats) and the magnet command (0 or 1);
 *                    the end of the input ends the loop.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "policy.h"

void pechain_run(void); /* control_loop.c */

void board_read_observation(double obs[PECHAIN_OBS_SIZE])
{
    for (int i = 0; i < PECHAIN_OBS_SIZE; ++i)
        if (scanf("%la", &obs[i]) != 1)
            exit(0); /* no more observations: the run is over */
}

void board_set_servo_rate(int servo, double fraction)
{
    printf("%s%a", servo ? " " : "", fraction);
}

void board_set_magnet(int on)
{
    printf(" %d\n", on ? 1 : 0);
}

void board_wait_for_tick(void)
{
    fflush(stdout);
}

static int run_raw(void)
{
    int32_t obs[PECHAIN_OBS_SIZE];
    int32_t act[PECHAIN_ACTION_SIZE];
    for (;;) {
        for (int i = 0; i < PECHAIN_OBS_SIZE; ++i) {
            long v;
            if (scanf("%ld", &v) != 1)
                return 0;
            obs[i] = (int32_t)v;
        }
        pechain_policy_raw(obs, act);
        for (int k = 0; k < PECHAIN_ACTION_SIZE; ++k)
            printf("%s%ld", k ? " " : "", (long)act[k]);
        printf("\n");
    }
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "raw") == 0)
        return run_raw();
    if (argc == 2 && strcmp(argv[1], "loop") == 0) {
        pechain_run(); /* returns only through exit(0) at the end of the input */
        return 0;
    }
    fprintf(stderr, "usage: %s raw|loop < observations\n", argv[0]);
    return 2;
}
