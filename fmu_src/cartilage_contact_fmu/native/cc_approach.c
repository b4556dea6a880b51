/* CartilageContactApproachNative model file: in progress */
