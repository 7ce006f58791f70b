/* av_syllable: the prosody features of one syllable (lib/README.md, "Prosody").
 *
 * The interface between the prosody front-end (which emits syllables as they
 * complete) and the inference layer (which puts them on its time grid). Kept
 * in its own header so both sides depend on this struct only.
 */
#ifndef AV_SYLLABLE_H
#define AV_SYLLABLE_H

typedef struct av_syllable {
    double start, end;    /* seconds from the start of the stream */
    double peak;          /* time of the intensity peak, seconds */
    double f0_hz;         /* exp(mean log F0) over voiced hops; NAN when unvoiced */
    double intensity_db;  /* mean intensity over the syllable, dB */
    double length;        /* end - start, seconds */
    /* The speaker's references when the syllable ended (the front-end's
     * running estimates; lib/README.md, "Prosody per speaker"): the inference
     * layer sees intensity relative to level_db and pitch relative to
     * f0_ref_hz, so a model learned from some voices and microphones works
     * for another. 0 (a syllable made by hand): none, the absolute scale. */
    double level_db;      /* the median intensity of the latest syllables */
    double f0_ref_hz;     /* the median F0 of the latest voiced syllables */
} av_syllable;

#endif
