#!/bin/sh
"${FMUCHECK:-fmuCheck.linux64}" -k me -h 2.0 -s 600.0 -n 0 -l 4 -i CartilageContactNative_in.csv -o CartilageContactNative_cc.csv -e CartilageContactNative_cc.log CartilageContactNative.fmu
