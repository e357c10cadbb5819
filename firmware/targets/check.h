/* The check counter of the targets' host tests (test_app.c, stm32f4/test_hal.c): CHECK(cond) counts
 * each check and prints the failed ones; check_summary prints "NAME checks: P/N passed", which the
 * Python tests read, and returns the exit status (0 iff every check passed). */
#ifndef MRACT_TARGET_CHECK_H
#define MRACT_TARGET_CHECK_H

#include <stdio.h>

static int checks, passed;
#define CHECK(cond)                                                                                   \
    do {                                                                                              \
        checks++;                                                                                     \
        if (cond) passed++;                                                                           \
        else printf("FAIL line %d: %s\n", __LINE__, #cond);                                           \
    } while (0)

static int check_summary(const char *name)
{
    printf("%s checks: %d/%d passed\n", name, passed, checks);
    return passed == checks ? 0 : 1;
}

#endif
