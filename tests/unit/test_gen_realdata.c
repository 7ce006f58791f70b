#include "av_test.h"
int main(void){return av_test_end();}
