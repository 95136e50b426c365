# Recorded pedestrian crowds shipped with heightnav: the ETH/UCY scenes of the
# trajectory-prediction literature, in the common "frame ped_id x y" text format
# (metres, world frame of each recording), gzip-compressed. See README.md (this folder)
# for the source and the terms of use.
#
# fps: frames per second of the FRAME NUMBERS (not of the annotation): a person's
# positions k frames apart are k / fps seconds apart. The files number frames of the
# original videos and keep every 10th: UCY videos run at 25 fps (0.4 s between rows);
# the ETH sequence's frame numbers run at 15 fps (its original annotation, obsmat.txt,
# has 6 frames per 0.4 s step and its velocity column agrees), so 10 frames are 0.67 s
# there. Read at 0.4 s, ETH's people would walk at 2.4 m/s.
eth:   {file: biwi_eth.txt.gz,      fps: 15.0, source: "ETH BIWI walking pedestrians, seq_eth (Pellegrini et al. 2009)"}
hotel: {file: biwi_hotel.txt.gz,    fps: 25.0, source: "ETH BIWI walking pedestrians, seq_hotel (Pellegrini et al. 2009)"}
univ:  {file: students001.txt.gz,   fps: 25.0, source: "UCY crowds-by-example, students01 (Lerner et al. 2007)"}
univ3: {file: students003.txt.gz,   fps: 25.0, source: "UCY crowds-by-example, students03 (Lerner et al. 2007)"}
zara1: {file: crowds_zara01.txt.gz, fps: 25.0, source: "UCY crowds-by-example, zara01 (Lerner et al. 2007)"}
zara2: {file: crowds_zara02.txt.gz, fps: 25.0, source: "UCY crowds-by-example, zara02 (Lerner et al. 2007)"}
