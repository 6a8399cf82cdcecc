<boost_serialization><DB><distLSB_>0.2</DB>
