/* The few JSON writers the driver's machine-readable output needs. */
#ifndef SPH_JSON_H
#define SPH_JSON_H

#include <stdio.h>

/* A string, quoted and escaped; null for NULL. */
void sph_json_string(FILE *out, const char *text);
/* A number that reads back to the same double; null when not finite. */
void sph_json_number(FILE *out, double value);
/* "key": value, followed by ", " unless last. */
void sph_json_number_field(FILE *out, const char *key, double value, int last);
void sph_json_string_field(FILE *out, const char *key, const char *text, int last);
void sph_json_bool_field(FILE *out, const char *key, int value, int last);
/* The names of an effects mask, as a JSON list. */
void sph_json_effects(FILE *out, unsigned effects);

#endif
