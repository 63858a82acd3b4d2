<?xml version="1.0"?>
<!--
LBP cascade for 'person', 16x40 window, trained by models/training/train_cascade.py (python backend) on runs/datasets/rgb_cascade
boost GAB, stumps, minHitRate 0.995, maxFalseAlarm 0.5, weightTrim 0.95, numPos 3952, numNeg 3952, seed 0
18 stages in 2634 s
stage 0: 8 weak, HR 0.9961, FA 0.4243, negatives acceptance 1.00e+00, 59 s
stage 1: 9 weak, HR 0.9951, FA 0.4792, negatives acceptance 3.22e-01, 74 s
stage 2: 12 weak, HR 0.9951, FA 0.4612, negatives acceptance 1.46e-01, 185 s
stage 3: 14 weak, HR 0.9951, FA 0.4694, negatives acceptance 6.39e-02, 211 s
stage 4: 15 weak, HR 0.9951, FA 0.4819, negatives acceptance 2.77e-02, 88 s
stage 5: 18 weak, HR 0.9951, FA 0.4982, negatives acceptance 1.40e-02, 99 s
stage 6: 19 weak, HR 0.9951, FA 0.4696, negatives acceptance 7.36e-03, 102 s
stage 7: 19 weak, HR 0.9951, FA 0.4607, negatives acceptance 3.24e-03, 150 s
stage 8: 21 weak, HR 0.9951, FA 0.4667, negatives acceptance 1.80e-03, 245 s
stage 9: 20 weak, HR 0.9951, FA 0.4986, negatives acceptance 9.30e-04, 88 s
stage 10: 22 weak, HR 0.9951, FA 0.4787, negatives acceptance 5.16e-04, 122 s
stage 11: 23 weak, HR 0.9951, FA 0.4972, negatives acceptance 2.92e-04, 101 s
stage 12: 26 weak, HR 0.9951, FA 0.4676, negatives acceptance 1.48e-04, 122 s
stage 13: 26 weak, HR 0.9951, FA 0.4745, negatives acceptance 8.00e-05, 135 s
stage 14: 26 weak, HR 0.9952, FA 0.4876, negatives acceptance 3.83e-05, 129 s
stage 15: 30 weak, HR 0.9952, FA 0.4810, negatives acceptance 2.64e-05, 151 s
stage 16: 29 weak, HR 0.9952, FA 0.4767, negatives acceptance 1.27e-05, 223 s
stage 17: 33 weak, HR 0.9952, FA 0.4927, negatives acceptance 6.36e-06, 348 s
-->
<opencv_storage>
<cascade>
  <stageType>BOOST</stageType>
  <featureType>LBP</featureType>
  <height>40</height>
  <width>16</width>
  <stageParams>
    <boostType>GAB</boostType>
    <minHitRate>0.995</minHitRate>
    <maxFalseAlarm>0.5</maxFalseAlarm>
    <weightTrimRate>0.95</weightTrimRate>
    <maxDepth>1</maxDepth>
    <maxWeakCount>100</maxWeakCount></stageParams>
  <featureParams>
    <maxCatCount>256</maxCatCount>
    <featSize>1</featSize></featureParams>
  <stageNum>18</stageNum>
  <stages>
    <!-- stage 0 -->
    <_>
      <maxWeakCount>8</maxWeakCount>
      <stageThreshold>-1.47309935</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 218 -486546649 577692231 -1072749406 -2098559350 1357603639 1911808458 -169391609 1895301095</internalNodes>
          <leafValues>
            -0.645273447 0.536976099</leafValues></_>
        <_>
          <internalNodes>
            0 -1 230 -403701993 -422582401 -554221390 -1999390325 -1064311545 840688139 -792501472 1616373367</internalNodes>
          <leafValues>
            -0.549249113 0.470713854</leafValues></_>
        <_>
          <internalNodes>
            0 -1 341 -1049633 -12992513 -138773526 -269287425 -805437969 1609891831 -134874785 1979054079</internalNodes>
          <leafValues>
            -0.43597734 0.529359639</leafValues></_>
        <_>
          <internalNodes>
            0 -1 347 -2097276 1929601539 -1073685848 -779622208 -91362868 -356515712 -225324882 1078039250</internalNodes>
          <leafValues>
            -0.456217825 0.440998137</leafValues></_>
        <_>
          <internalNodes>
            0 -1 167 -409031380 -311190017 -506484978 -360725749 1439918447 1962121911 -610300381 1675622015</internalNodes>
          <leafValues>
            -0.570965111 0.277361363</leafValues></_>
        <_>
          <internalNodes>
            0 -1 209 -672665942 581684993 -1852929622 -2105349143 -157814074 281051419 -1035482796 -990904337</internalNodes>
          <leafValues>
            -0.444311321 0.341519415</leafValues></_>
        <_>
          <internalNodes>
            0 -1 270 -805328601 1063237023 -244904410 804755902 1737051005 2012472303 -845176961 2147482478</internalNodes>
          <leafValues>
            -0.43334499 0.360265583</leafValues></_>
        <_>
          <internalNodes>
            0 -1 243 -755503577 1177222941 -49485 -475074782 1426023168 1735587156 -1749063945 -258477257</internalNodes>
          <leafValues>
            -0.365380526 0.422734112</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 1 -->
    <_>
      <maxWeakCount>9</maxWeakCount>
      <stageThreshold>-1.32548976</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 202 -352321753 -1358956545 -155211230 -422119574 -470057179 2013263247 -139495676 1962405347</internalNodes>
          <leafValues>
            -0.591172218 0.411622286</leafValues></_>
        <_>
          <internalNodes>
            0 -1 213 -285216777 -1535186073 -421286166 -1427198238 -805310465 1442840503 -536905225 -185077769</internalNodes>
          <leafValues>
            -0.424822688 0.458786488</leafValues></_>
        <_>
          <internalNodes>
            0 -1 293 -151015666 -75498129 -73979764 -738340422 -149946405 1368127967 -205558296 1895030694</internalNodes>
          <leafValues>
            -0.453435153 0.380913258</leafValues></_>
        <_>
          <internalNodes>
            0 -1 225 -150995057 -972488865 -1111544948 -38076569 1736078661 1919016567 -445176285 -425197786</internalNodes>
          <leafValues>
            -0.386927634 0.43592158</leafValues></_>
        <_>
          <internalNodes>
            0 -1 315 -82 -1152417801 -1638036352 -849874955 -554077221 2128914765 -65381003 1979056038</internalNodes>
          <leafValues>
            -0.58268708 0.24132593</leafValues></_>
        <_>
          <internalNodes>
            0 -1 168 1861922063 782170095 -158425330 -1393758234 2145352533 620494747 -184598780 1728051191</internalNodes>
          <leafValues>
            -0.631485522 0.17370224</leafValues></_>
        <_>
          <internalNodes>
            0 -1 190 788083983 498400519 -1730963017 -1214716098 1168585677 -122622803 -165708324 -1394278460</internalNodes>
          <leafValues>
            -0.384849727 0.345263034</leafValues></_>
        <_>
          <internalNodes>
            0 -1 210 1660874534 -1329285073 -622619730 -1866011738 -1825111579 -2023904476 -160225900 -187241116</internalNodes>
          <leafValues>
            -0.443492204 0.294275314</leafValues></_>
        <_>
          <internalNodes>
            0 -1 185 -1531450833 737967966 -2028031830 -2100649782 133132143 1987050863 -16839420 1660335718</internalNodes>
          <leafValues>
            -0.555082202 0.21536538</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 2 -->
    <_>
      <maxWeakCount>12</maxWeakCount>
      <stageThreshold>-1.18410456</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 254 -403701969 556707139 -134221893 -206319821 -289674001 -981992081 -490749201 -524296153</internalNodes>
          <leafValues>
            -0.282256365 0.588413596</leafValues></_>
        <_>
          <internalNodes>
            0 -1 129 -134217729 -287376426 -17425 -269026818 -1027 -71312681 -651 -134742026</internalNodes>
          <leafValues>
            -0.389245898 0.40079999</leafValues></_>
        <_>
          <internalNodes>
            0 -1 331 -134487041 -43974681 -1074218319 -4511190 35062409 -61579651 2013263839 1940062979</internalNodes>
          <leafValues>
            -0.313608438 0.444699585</leafValues></_>
        <_>
          <internalNodes>
            0 -1 95 -268439753 -52956689 -353375996 -386478118 -424286425 1433922495 -151576272 -185270412</internalNodes>
          <leafValues>
            -0.405170083 0.355997056</leafValues></_>
        <_>
          <internalNodes>
            0 -1 285 2013262607 589495591 -285233865 854785798 -33732849 999292798 -1442975779 -454033585</internalNodes>
          <leafValues>
            -0.287725538 0.402311355</leafValues></_>
        <_>
          <internalNodes>
            0 -1 278 1675535790 -1241530378 -17060822 -405217450 -104858385 1036713381 -757529873 1728049023</internalNodes>
          <leafValues>
            -0.393242866 0.306742758</leafValues></_>
        <_>
          <internalNodes>
            0 -1 338 -570443993 -872847413 -5387936 1793914289 937384222 1483840571 -37887114 1962392510</internalNodes>
          <leafValues>
            -0.610588074 0.15675877</leafValues></_>
        <_>
          <internalNodes>
            0 -1 321 698003407 2079045431 -1140869261 -42766368 1836320589 217322813 1137560783 -446335164</internalNodes>
          <leafValues>
            -0.34282729 0.356893092</leafValues></_>
        <_>
          <internalNodes>
            0 -1 290 -957354010 -627123762 -191377214 -80282094 1702062693 553711438 -423897622 -419958842</internalNodes>
          <leafValues>
            -0.370500326 0.294518024</leafValues></_>
        <_>
          <internalNodes>
            0 -1 227 2002774822 -1296915678 -1617370578 -210255473 -1758045887 -1056837115 -128492372 -458757148</internalNodes>
          <leafValues>
            -0.332735986 0.316502124</leafValues></_>
        <_>
          <internalNodes>
            0 -1 69 179316549 213899223 1240874558 -1345561608 863780988 2129443738 -1344069698 -1393018464</internalNodes>
          <leafValues>
            -0.475255936 0.211846158</leafValues></_>
        <_>
          <internalNodes>
            0 -1 271 -940037330 800781265 -590953080 -414262401 2079023085 1841017021 -1143410394 2112091617</internalNodes>
          <leafValues>
            -0.480668396 0.212563112</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 3 -->
    <_>
      <maxWeakCount>14</maxWeakCount>
      <stageThreshold>-1.23012853</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 332 1945631743 1399819310 -268519169 -1275069185 -33554945 -1383205013 -453179201 9409695</internalNodes>
          <leafValues>
            -0.303370774 0.514736533</leafValues></_>
        <_>
          <internalNodes>
            0 -1 292 -134222866 -204744193 -79706198 -135607569 -136317953 -136791174 -1141266 -201983130</internalNodes>
          <leafValues>
            -0.405680776 0.367913306</leafValues></_>
        <_>
          <internalNodes>
            0 -1 336 -543164433 -537190537 -2666516 -271458853 -6554629 1834207047 -23151745 1960033767</internalNodes>
          <leafValues>
            -0.43383944 0.309428424</leafValues></_>
        <_>
          <internalNodes>
            0 -1 246 -406061557 -1154810105 -136265 -1314243806 -453696403 -730464385 -172132949 -190581962</internalNodes>
          <leafValues>
            -0.301584303 0.37319839</leafValues></_>
        <_>
          <internalNodes>
            0 -1 6 243212469 -1342800899 278284135 -1359073795 821632957 -34653523 1184789328 2129182388</internalNodes>
          <leafValues>
            -0.450254679 0.279155761</leafValues></_>
        <_>
          <internalNodes>
            0 -1 222 -269488857 17945575 -442762817 972732221 13060364 1295214971 -992520193 1692593926</internalNodes>
          <leafValues>
            -0.351060927 0.308990479</leafValues></_>
        <_>
          <internalNodes>
            0 -1 232 -276844754 268420863 -519469002 -1953124790 -154180513 1941801467 -472939977 1693908966</internalNodes>
          <leafValues>
            -0.404425651 0.292745352</leafValues></_>
        <_>
          <internalNodes>
            0 -1 140 -353382517 -1563588612 1595660270 -1360087877 -1145857155 1926748547 -1610646220 2012216315</internalNodes>
          <leafValues>
            -0.534034014 0.158139572</leafValues></_>
        <_>
          <internalNodes>
            0 -1 175 -285481171 625634095 -525133 -244040257 2004833897 2138904419 -1344706051 -407371965</internalNodes>
          <leafValues>
            -0.295866191 0.335522294</leafValues></_>
        <_>
          <internalNodes>
            0 -1 241 1711275983 1912536943 2143275682 858439679 -428360195 -881465801 -1210116705 -190579258</internalNodes>
          <leafValues>
            -0.208606988 0.424586862</leafValues></_>
        <_>
          <internalNodes>
            0 -1 90 -680333726 14062351 -436491642 -1599354280 888563493 889669571 -1228244124 -521142364</internalNodes>
          <leafValues>
            -0.343401909 0.28008607</leafValues></_>
        <_>
          <internalNodes>
            0 -1 109 -1511125195 1069395515 1558028966 -1133323838 2096857023 2079888527 -1444203740 -1326385276</internalNodes>
          <leafValues>
            -0.372884572 0.248880491</leafValues></_>
        <_>
          <internalNodes>
            0 -1 224 -962768925 1158235151 -876818113 -742653691 1233600717 -806053641 -1535737876 1657513220</internalNodes>
          <leafValues>
            -0.321622819 0.279910862</leafValues></_>
        <_>
          <internalNodes>
            0 -1 307 1937345324 369662336 1393793535 2065016559 328033509 -1926944506 -2129976177 596320910</internalNodes>
          <leafValues>
            -0.348476082 0.257439554</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 4 -->
    <_>
      <maxWeakCount>15</maxWeakCount>
      <stageThreshold>-1.27168441</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 255 1676660587 -38027457 -268569038 -214438081 1124061039 -327680185 -453062933 -526130413</internalNodes>
          <leafValues>
            -0.27341491 0.506976724</leafValues></_>
        <_>
          <internalNodes>
            0 -1 8 -151004321 -8456377 -1392657 -285278210 -687934380 -268436107 -134 -50340097</internalNodes>
          <leafValues>
            -0.340458423 0.386541367</leafValues></_>
        <_>
          <internalNodes>
            0 -1 305 -486543425 661416830 -285627718 867399667 -452990993 217380671 1694436590 1626863103</internalNodes>
          <leafValues>
            -0.30855605 0.344213247</leafValues></_>
        <_>
          <internalNodes>
            0 -1 93 -271603729 -1493444609 -606360790 -1426407838 -16795945 -1483671239 -364987164 -520818716</internalNodes>
          <leafValues>
            -0.341956705 0.307253569</leafValues></_>
        <_>
          <internalNodes>
            0 -1 348 2004859899 -207772693 -134698565 1534971837 -1151523922 -369089024 -9799237 322974536</internalNodes>
          <leafValues>
            -0.271671921 0.369478315</leafValues></_>
        <_>
          <internalNodes>
            0 -1 195 -193532562 1086381869 -2212342 -1548034746 267284821 1702216831 -137141387 1926755907</internalNodes>
          <leafValues>
            -0.477736354 0.203753769</leafValues></_>
        <_>
          <internalNodes>
            0 -1 184 -402657529 -8388609 -134238684 -117512593 -134219873 -708837378 -134219900 -191369248</internalNodes>
          <leafValues>
            -0.288823962 0.32812798</leafValues></_>
        <_>
          <internalNodes>
            0 -1 286 -420043409 197821217 -1383131281 -1208343805 1573324413 1219313625 1119671532 1861711459</internalNodes>
          <leafValues>
            -0.305762589 0.314107478</leafValues></_>
        <_>
          <internalNodes>
            0 -1 264 -83901458 498986411 1818798434 -1342441094 -223770761 2032649215 -956628098 1911940855</internalNodes>
          <leafValues>
            -0.460538 0.191886291</leafValues></_>
        <_>
          <internalNodes>
            0 -1 75 259004173 904297765 1632902639 1057908591 1842940648 -371801641 -1936628808 -1444933852</internalNodes>
          <leafValues>
            -0.41532287 0.241411746</leafValues></_>
        <_>
          <internalNodes>
            0 -1 228 -898112146 -481494025 -160839474 -648950817 -828914444 -773590633 -809582140 -251662378</internalNodes>
          <leafValues>
            -0.322041512 0.285335749</leafValues></_>
        <_>
          <internalNodes>
            0 -1 141 1850730245 -1493495235 1860042572 -363922612 2063214900 1731824603 -778700208 2012347388</internalNodes>
          <leafValues>
            -0.555246413 0.191139236</leafValues></_>
        <_>
          <internalNodes>
            0 -1 194 -419496018 10145543 -203949082 -490153098 -31367915 1141163267 -556674660 1622243074</internalNodes>
          <leafValues>
            -0.492169708 0.169689</leafValues></_>
        <_>
          <internalNodes>
            0 -1 303 636948260 926931213 273681128 322031883 134159055 982161752 -1336258101 608994048</internalNodes>
          <leafValues>
            -0.486419052 0.188560724</leafValues></_>
        <_>
          <internalNodes>
            0 -1 187 1324789280 -1543505633 42864386 -1427574814 -717393041 1587280815 -299035308 1182072660</internalNodes>
          <leafValues>
            -0.620195508 0.1244177</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 5 -->
    <_>
      <maxWeakCount>18</maxWeakCount>
      <stageThreshold>-1.27300704</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 123 -419437033 -168890497 -285212813 -8388689 -956609027 -369623681 -453546049 -453509593</internalNodes>
          <leafValues>
            -0.216780409 0.542731941</leafValues></_>
        <_>
          <internalNodes>
            0 -1 294 -526545 825292653 -1255991813 840102694 -1382348785 -1151009727 -1393607729 -458227858</internalNodes>
          <leafValues>
            -0.370662391 0.278507799</leafValues></_>
        <_>
          <internalNodes>
            0 -1 267 1801432047 785234910 1400819106 -290148400 1005549405 2133844709 -36715664 2000141410</internalNodes>
          <leafValues>
            -0.524354219 0.175512105</leafValues></_>
        <_>
          <internalNodes>
            0 -1 304 -146804965 -1245974737 -16795590 -1145979330 1702132508 1299513189 1904203775 1943512375</internalNodes>
          <leafValues>
            -0.246158823 0.390295744</leafValues></_>
        <_>
          <internalNodes>
            0 -1 201 -1781006770 -541068297 -623140702 -84217473 -565585441 -134759489 -537135716 -1259930908</internalNodes>
          <leafValues>
            -0.341854513 0.244298443</leafValues></_>
        <_>
          <internalNodes>
            0 -1 250 -1551914517 1004695029 -1073796430 -1278103565 -940069489 1551695869 788170223 -1066160641</internalNodes>
          <leafValues>
            -0.209033713 0.408707976</leafValues></_>
        <_>
          <internalNodes>
            0 -1 263 -1342200155 70178082 492644495 -839594738 1944007515 2091062143 -7505036 2142371217</internalNodes>
          <leafValues>
            -0.46694237 0.167038575</leafValues></_>
        <_>
          <internalNodes>
            0 -1 111 1827964192 811089463 1234600143 330351024 -846902971 -1394882293 -910180392 -453970590</internalNodes>
          <leafValues>
            -0.388162732 0.229219675</leafValues></_>
        <_>
          <internalNodes>
            0 -1 25 -1644552907 -1107394561 1475174123 -1181216792 1996218301 -1352204291 -21250051 -97980740</internalNodes>
          <leafValues>
            -0.204248324 0.42782855</leafValues></_>
        <_>
          <internalNodes>
            0 -1 144 110819111 -2013344086 -29561918 -1416173592 1534015261 361442140 -1178698388 2012936937</internalNodes>
          <leafValues>
            -0.412141949 0.223711982</leafValues></_>
        <_>
          <internalNodes>
            0 -1 316 -576721101 -1353712321 -1265283546 1742147867 -223696561 1598631951 -407957377 2011685823</internalNodes>
          <leafValues>
            -0.37670669 0.206310704</leafValues></_>
        <_>
          <internalNodes>
            0 -1 207 1860611950 -1318336737 404367776 -1173823030 1865106159 2139837709 -1344777226 1992548887</internalNodes>
          <leafValues>
            -0.31682241 0.270113051</leafValues></_>
        <_>
          <internalNodes>
            0 -1 56 130819872 91389783 -2063116890 -295744030 368394052 1360526867 -910511043 -454133811</internalNodes>
          <leafValues>
            -0.419298232 0.199905902</leafValues></_>
        <_>
          <internalNodes>
            0 -1 308 -140514309 -149346264 2126184441 -248517751 1190587455 -1434853521 845381915 1109615403</internalNodes>
          <leafValues>
            -0.241839275 0.368967861</leafValues></_>
        <_>
          <internalNodes>
            0 -1 91 -191829570 -1403485451 -208252538 477129626 1389703239 565601863 -255354676 -693776762</internalNodes>
          <leafValues>
            -0.301697701 0.288591266</leafValues></_>
        <_>
          <internalNodes>
            0 -1 268 -1509986293 -1518937097 -1307150366 -1371507306 1184839500 139519028 1806377076 1416738598</internalNodes>
          <leafValues>
            -0.530365705 0.150770664</leafValues></_>
        <_>
          <internalNodes>
            0 -1 77 177185316 260054797 -2004090978 2075103186 465915244 69466015 -1227108983 -156827866</internalNodes>
          <leafValues>
            -0.345099658 0.225973323</leafValues></_>
        <_>
          <internalNodes>
            0 -1 245 1611345794 466351947 18060179 -244189049 1091194063 -598085329 -470038070 -1851741120</internalNodes>
          <leafValues>
            -0.30872038 0.275872231</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 6 -->
    <_>
      <maxWeakCount>19</maxWeakCount>
      <stageThreshold>-1.3218118</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 137 -2106401 -1342251029 -285217050 -1359037459 -558368834 -1343265281 -16844844 -318769409</internalNodes>
          <leafValues>
            -0.241253972 0.442435205</leafValues></_>
        <_>
          <internalNodes>
            0 -1 299 -203425825 36174669 -108004330 -209981189 -940848691 -2054426353 -410009204 -251665937</internalNodes>
          <leafValues>
            -0.347331434 0.300790071</leafValues></_>
        <_>
          <internalNodes>
            0 -1 297 1727998478 -16658337 -678188758 -1211568286 -503628822 2127273883 -136641662 1084551842</internalNodes>
          <leafValues>
            -0.48459363 0.179787606</leafValues></_>
        <_>
          <internalNodes>
            0 -1 249 1694490415 -146936730 -84033985 -147071121 1727972829 -999952401 -171979601 -521680585</internalNodes>
          <leafValues>
            -0.173571944 0.443467706</leafValues></_>
        <_>
          <internalNodes>
            0 -1 7 -218421377 -200381 -290002577 -1411465633 -40151216 -852847 -16844004 2092758420</internalNodes>
          <leafValues>
            -0.405184746 0.20333524</leafValues></_>
        <_>
          <internalNodes>
            0 -1 301 2145062688 2147220995 1911496886 1939985675 1741120312 1991763711 -2081734215 1901584006</internalNodes>
          <leafValues>
            -0.309180766 0.273266613</leafValues></_>
        <_>
          <internalNodes>
            0 -1 223 -289413137 934784294 2076704603 -67375315 2101703823 757544919 -1451235843 -219680922</internalNodes>
          <leafValues>
            -0.195074201 0.403781474</leafValues></_>
        <_>
          <internalNodes>
            0 -1 97 -285299329 -319424961 -15038046 -1158754594 -211953225 -204026121 -489505244 -529080591</internalNodes>
          <leafValues>
            -0.327365339 0.232200712</leafValues></_>
        <_>
          <internalNodes>
            0 -1 76 108279597 267413802 1068736698 -1816424238 1468873309 -1349622995 -270968136 -1398515412</internalNodes>
          <leafValues>
            -0.425197959 0.185191542</leafValues></_>
        <_>
          <internalNodes>
            0 -1 130 710813454 -1686578981 563666882 -1598521354 1614111308 1905699215 -288194715 1962146806</internalNodes>
          <leafValues>
            -0.487205178 0.151200518</leafValues></_>
        <_>
          <internalNodes>
            0 -1 342 647704359 930366239 -1598766550 -518794716 -1802908945 2092814298 -55747733 1927280264</internalNodes>
          <leafValues>
            -0.410233051 0.16372849</leafValues></_>
        <_>
          <internalNodes>
            0 -1 88 -1015558298 63139299 -25252178 -1074020946 -1250535681 1173748693 -572584196 -457184694</internalNodes>
          <leafValues>
            -0.201918393 0.351819366</leafValues></_>
        <_>
          <internalNodes>
            0 -1 147 1602138181 -1118194215 807012908 -1345572096 -738566675 2104055079 1717522524 616185308</internalNodes>
          <leafValues>
            -0.330115706 0.221273661</leafValues></_>
        <_>
          <internalNodes>
            0 -1 49 607260449 -1544305249 1056444838 720089987 1867711255 610832218 -1210147507 921877941</internalNodes>
          <leafValues>
            -0.409164995 0.169499725</leafValues></_>
        <_>
          <internalNodes>
            0 -1 142 -292597976 664784732 -368054304 -898305348 -154854076 -761024104 -873470704 1983569203</internalNodes>
          <leafValues>
            -0.518102467 0.119598284</leafValues></_>
        <_>
          <internalNodes>
            0 -1 234 -1493258692 657706853 280166402 -1960145598 1821628639 1600156691 -1328854901 1962115780</internalNodes>
          <leafValues>
            -0.369473368 0.200796202</leafValues></_>
        <_>
          <internalNodes>
            0 -1 284 -190841553 1527549231 -688992267 -1318129745 1702573195 -1351024643 -1763760884 -1673789649</internalNodes>
          <leafValues>
            -0.189423367 0.386355817</leafValues></_>
        <_>
          <internalNodes>
            0 -1 323 1115503591 65203951 -1108492327 -67244053 -453151415 -2000623868 -151128946 -1059216830</internalNodes>
          <leafValues>
            -0.261159807 0.286948115</leafValues></_>
        <_>
          <internalNodes>
            0 -1 68 1757367561 124682239 -268714833 -1107644674 -570996969 1329577583 -958544177 -395575569</internalNodes>
          <leafValues>
            -0.204603359 0.353696883</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 7 -->
    <_>
      <maxWeakCount>19</maxWeakCount>
      <stageThreshold>-1.25818431</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 136 -6553601 -90499 -16842962 -84082828 -4751491 -270893185 -52619 -1342734493</internalNodes>
          <leafValues>
            -0.249411762 0.422478378</leafValues></_>
        <_>
          <internalNodes>
            0 -1 108 -419430553 -142835843 -595906 -802889 -155723803 -17727617 -403460675 -185076110</internalNodes>
          <leafValues>
            -0.315666109 0.329753727</leafValues></_>
        <_>
          <internalNodes>
            0 -1 5 853429183 -1229299205 674925989 1862162420 -1074188289 -34429957 -20038339 2130611429</internalNodes>
          <leafValues>
            -0.354057699 0.228575066</leafValues></_>
        <_>
          <internalNodes>
            0 -1 349 402602751 994773895 859277501 -1680850707 -90191445 -661880384 532263871 600682698</internalNodes>
          <leafValues>
            -0.278747588 0.27844429</leafValues></_>
        <_>
          <internalNodes>
            0 -1 212 -1459624154 -136587973 -16795422 -1338072634 -402665473 -135726403 -805891356 -253713792</internalNodes>
          <leafValues>
            -0.351658463 0.258364081</leafValues></_>
        <_>
          <internalNodes>
            0 -1 181 -432279698 1283649023 -235865682 -1043830002 1666541383 1142050625 -890800793 1668806498</internalNodes>
          <leafValues>
            -0.422676742 0.199539602</leafValues></_>
        <_>
          <internalNodes>
            0 -1 117 -482367643 -17248333 -1225003270 -436211934 -858318900 -705364225 -420139105 -454635706</internalNodes>
          <leafValues>
            -0.267844826 0.28763783</leafValues></_>
        <_>
          <internalNodes>
            0 -1 98 -831574249 -11273313 -127168612 -218912272 -121406473 -419954725 -21520304 -252493915</internalNodes>
          <leafValues>
            -0.266014308 0.272792906</leafValues></_>
        <_>
          <internalNodes>
            0 -1 345 922625931 -19 -252496965 190949038 1442791343 2093002628 930951245 1070341023</internalNodes>
          <leafValues>
            -0.238307357 0.292987496</leafValues></_>
        <_>
          <internalNodes>
            0 -1 203 -142614780 -4719782 -238663160 -85209352 -405020710 -177755679 -692471490 -995690297</internalNodes>
          <leafValues>
            -0.274583668 0.265547544</leafValues></_>
        <_>
          <internalNodes>
            0 -1 298 -403705978 594201959 -268447818 -776734305 -210251800 -858916889 -456174168 -731917218</internalNodes>
          <leafValues>
            -0.263292879 0.284276158</leafValues></_>
        <_>
          <internalNodes>
            0 -1 282 -1140949433 598892507 2147428921 -1113903446 255739851 -1940562163 -16797798 -43925538</internalNodes>
          <leafValues>
            -0.193519115 0.364208043</leafValues></_>
        <_>
          <internalNodes>
            0 -1 269 1872740142 -277254181 1509521226 -338627594 1050306350 2133912287 -55924886 1926168365</internalNodes>
          <leafValues>
            -0.389764607 0.182618827</leafValues></_>
        <_>
          <internalNodes>
            0 -1 100 -1650843876 -1682316839 -1218789462 -1307428516 -24036419 1337650170 -71815244 -1225463456</internalNodes>
          <leafValues>
            -0.363484114 0.201605365</leafValues></_>
        <_>
          <internalNodes>
            0 -1 42 -1963393539 -617185412 1576959173 -911569032 782001791 -229547 -324093617 -357787992</internalNodes>
          <leafValues>
            -0.219773963 0.340736002</leafValues></_>
        <_>
          <internalNodes>
            0 -1 180 -471079322 -1998239873 1830021506 1119735054 666049893 113114771 -201374942 836226854</internalNodes>
          <leafValues>
            -0.461677343 0.152102694</leafValues></_>
        <_>
          <internalNodes>
            0 -1 13 -1992739663 1022856699 -1439362482 -824550180 1033547996 -1784707199 602611040 979039684</internalNodes>
          <leafValues>
            -0.392029583 0.184185177</leafValues></_>
        <_>
          <internalNodes>
            0 -1 283 -337121297 468340620 -4616197 -542099653 1232555149 -302751881 -973533980 -806130137</internalNodes>
          <leafValues>
            -0.215882495 0.331834376</leafValues></_>
        <_>
          <internalNodes>
            0 -1 86 1173431332 543992364 -1917814337 -1898388494 -794601703 1736040663 1001385133 -524489972</internalNodes>
          <leafValues>
            -0.389871091 0.172681853</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 8 -->
    <_>
      <maxWeakCount>21</maxWeakCount>
      <stageThreshold>-1.22124529</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 337 -79693313 -539555397 -711306834 -278931302 -1175917317 1296938179 -1829970819 1884522882</internalNodes>
          <leafValues>
            -0.361658722 0.307660103</leafValues></_>
        <_>
          <internalNodes>
            0 -1 125 -404226249 -1120161991 -1342722251 -1145589969 1861574109 -33554561 -788531489 -252444877</internalNodes>
          <leafValues>
            -0.221310705 0.422978878</leafValues></_>
        <_>
          <internalNodes>
            0 -1 275 -1890127889 -1016428625 -303046657 -1078328540 -544112899 -1886569161 2095677397 -270139529</internalNodes>
          <leafValues>
            -0.311692804 0.264079899</leafValues></_>
        <_>
          <internalNodes>
            0 -1 265 -339755138 -1347420229 2130623876 -1346404361 1610579899 -848429073 -33981666 -185073745</internalNodes>
          <leafValues>
            -0.256131172 0.28180778</leafValues></_>
        <_>
          <internalNodes>
            0 -1 309 -715138403 1635271989 -268454935 1101635733 -1510113112 -316807321 -1612283701 31440903</internalNodes>
          <leafValues>
            -0.241850764 0.297235727</leafValues></_>
        <_>
          <internalNodes>
            0 -1 166 -1394200818 -1343253099 -390519002 -1363366236 1602714190 1323809663 1570731616 1977081844</internalNodes>
          <leafValues>
            -0.514148772 0.128791898</leafValues></_>
        <_>
          <internalNodes>
            0 -1 239 2126249642 -764642001 -147473 -215289877 -964978867 -1673146837 -940161605 -1326383444</internalNodes>
          <leafValues>
            -0.259430498 0.295330971</leafValues></_>
        <_>
          <internalNodes>
            0 -1 134 -1344862461 1165062507 -1877782684 -319890474 336251721 1816338579 -289518738 2146401162</internalNodes>
          <leafValues>
            -0.384402812 0.163134903</leafValues></_>
        <_>
          <internalNodes>
            0 -1 85 209464581 768647859 -2114897505 -1143377213 710484300 704242399 -119076692 -2132255900</internalNodes>
          <leafValues>
            -0.461975098 0.158309102</leafValues></_>
        <_>
          <internalNodes>
            0 -1 87 -412122321 75036669 -1225344150 -44385174 1698125137 1965916143 -302102902 -489160762</internalNodes>
          <leafValues>
            -0.221292138 0.295921743</leafValues></_>
        <_>
          <internalNodes>
            0 -1 327 2006749309 2006280095 -1782510335 -1592065638 805372827 -1920891813 25912510 456137536</internalNodes>
          <leafValues>
            -0.292694122 0.225465655</leafValues></_>
        <_>
          <internalNodes>
            0 -1 198 -941693654 -627135633 76769952 -658105918 -460600835 -2077576261 -1079006304 -723079710</internalNodes>
          <leafValues>
            -0.282222569 0.244392753</leafValues></_>
        <_>
          <internalNodes>
            0 -1 257 1707583502 1732567058 -1610362849 1998400291 -762634904 209734169 -977058705 1621593866</internalNodes>
          <leafValues>
            -0.297499567 0.224569157</leafValues></_>
        <_>
          <internalNodes>
            0 -1 102 791415925 1039952853 -1416877604 -1163122432 -270968835 2147345021 -222481932 -257134752</internalNodes>
          <leafValues>
            -0.376215279 0.173506692</leafValues></_>
        <_>
          <internalNodes>
            0 -1 193 131497218 185642771 -962718524 -239541436 2016303464 2024590059 1051432351 1655143687</internalNodes>
          <leafValues>
            -0.344719678 0.187398717</leafValues></_>
        <_>
          <internalNodes>
            0 -1 40 248195694 167291248 -1050143392 -359764826 -373284635 -940354549 -226231749 1207442497</internalNodes>
          <leafValues>
            -0.427961528 0.161826491</leafValues></_>
        <_>
          <internalNodes>
            0 -1 151 -33555201 832851580 -1108427010 1566292925 -713777155 -371132547 1068807676 -1092622453</internalNodes>
          <leafValues>
            -0.146007076 0.462653488</leafValues></_>
        <_>
          <internalNodes>
            0 -1 103 1693081544 -1492212977 -2079882790 -1347508962 13858495 354689615 516841928 -495452378</internalNodes>
          <leafValues>
            -0.279003769 0.248548299</leafValues></_>
        <_>
          <internalNodes>
            0 -1 242 -421389024 -1492773493 146960432 111264070 1665673501 1581632539 -110624740 1411638322</internalNodes>
          <leafValues>
            -0.461372614 0.147251695</leafValues></_>
        <_>
          <internalNodes>
            0 -1 82 502775334 -1336944770 -36335666 -1560817310 -1948262028 -1247208799 -273346512 -1259074032</internalNodes>
          <leafValues>
            -0.432073027 0.162429377</leafValues></_>
        <_>
          <internalNodes>
            0 -1 127 148650767 84696192 -1058058202 -1449607162 -534912921 -1862555627 2145647380 983973614</internalNodes>
          <leafValues>
            -0.394369364 0.169222787</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 9 -->
    <_>
      <maxWeakCount>20</maxWeakCount>
      <stageThreshold>-1.29020357</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 107 -419435705 -38011009 -267655 -135282881 -268437507 -41951233 -25194497 -453509277</internalNodes>
          <leafValues>
            -0.174227983 0.533548892</leafValues></_>
        <_>
          <internalNodes>
            0 -1 133 -18882689 -76297765 -642428433 -287378598 -420816044 -386200659 -475268226 -16778241</internalNodes>
          <leafValues>
            -0.333752573 0.260022014</leafValues></_>
        <_>
          <internalNodes>
            0 -1 322 -86000673 -574891705 -249655241 913171970 1645693640 -910890171 -471787537 1743877380</internalNodes>
          <leafValues>
            -0.271811932 0.277799159</leafValues></_>
        <_>
          <internalNodes>
            0 -1 302 1725949743 596300566 -1399127533 -138810921 -460591121 1434763672 2061044137 547220410</internalNodes>
          <leafValues>
            -0.294057578 0.262196839</leafValues></_>
        <_>
          <internalNodes>
            0 -1 169 -288428250 782405593 -309250970 -1363229232 888106877 1490678523 -1079263231 1654516644</internalNodes>
          <leafValues>
            -0.479853898 0.167735174</leafValues></_>
        <_>
          <internalNodes>
            0 -1 199 -292123282 -1545871362 -451683158 -1426938216 -286998581 -702565177 -21306590 1990450820</internalNodes>
          <leafValues>
            -0.35144344 0.189198822</leafValues></_>
        <_>
          <internalNodes>
            0 -1 176 -419559667 20610393 -1112031349 -34439307 -2036875057 1295515375 -1476688417 -390594993</internalNodes>
          <leafValues>
            -0.238981321 0.276648909</leafValues></_>
        <_>
          <internalNodes>
            0 -1 124 511057215 397229007 -1860032006 -1213153346 314068415 503388171 894700500 -190644233</internalNodes>
          <leafValues>
            -0.293320298 0.222454771</leafValues></_>
        <_>
          <internalNodes>
            0 -1 51 -1614935263 1966920058 1414898920 -1343556876 815324669 781183435 -1686675900 1059736884</internalNodes>
          <leafValues>
            -0.364243031 0.198420331</leafValues></_>
        <_>
          <internalNodes>
            0 -1 288 1637297444 533697613 1741496490 -139470501 -946243651 2112418745 721315765 1686501858</internalNodes>
          <leafValues>
            -0.416665763 0.142560348</leafValues></_>
        <_>
          <internalNodes>
            0 -1 237 1726468967 -673121297 -1078220200 -206935126 -973777071 1516042063 -1317829137 -490219530</internalNodes>
          <leafValues>
            -0.213566422 0.30292207</leafValues></_>
        <_>
          <internalNodes>
            0 -1 174 -1363693813 426849719 -1086374097 1034055211 -1267188308 -814399491 -1342343684 -1879620489</internalNodes>
          <leafValues>
            -0.22749415 0.293110192</leafValues></_>
        <_>
          <internalNodes>
            0 -1 128 1865268765 -2078100512 550475241 -1950867754 1407652632 720687527 931723892 1946151922</internalNodes>
          <leafValues>
            -0.396173447 0.170628682</leafValues></_>
        <_>
          <internalNodes>
            0 -1 238 -27334202 42481494 -1746918270 -1873606397 128375233 -999817215 1803670696 -525994634</internalNodes>
          <leafValues>
            -0.320540786 0.20865947</leafValues></_>
        <_>
          <internalNodes>
            0 -1 41 929590625 -5498531 -1967534641 -335789744 -1418269531 -693989516 -1146033331 -1125610056</internalNodes>
          <leafValues>
            -0.243343055 0.273313403</leafValues></_>
        <_>
          <internalNodes>
            0 -1 332 -403662195 -649546998 1350828104 -258241881 -1282840120 -1157575392 6560782 268705820</internalNodes>
          <leafValues>
            -0.320717126 0.220050111</leafValues></_>
        <_>
          <internalNodes>
            0 -1 235 -1495077584 -1252729449 -1237347146 -1218829324 1744463870 -674425953 -60145422 1892926563</internalNodes>
          <leafValues>
            -0.327014416 0.203778252</leafValues></_>
        <_>
          <internalNodes>
            0 -1 289 652425543 128018247 -1945959849 604586286 1566866501 -2011911091 601821158 1876814662</internalNodes>
          <leafValues>
            -0.29528904 0.233039424</leafValues></_>
        <_>
          <internalNodes>
            0 -1 61 763512612 -822141507 -705469976 -466047764 -219757595 1451264733 -659326428 808583396</internalNodes>
          <leafValues>
            -0.506178558 0.129099995</leafValues></_>
        <_>
          <internalNodes>
            0 -1 296 1676150565 -1108094919 -1580944752 -209726585 1336799109 1744048074 -1504832978 1882320070</internalNodes>
          <leafValues>
            -0.328880012 0.190865502</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 10 -->
    <_>
      <maxWeakCount>22</maxWeakCount>
      <stageThreshold>-1.09795856</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 3 -336331273 -521617502 -1082785849 -268435982 -118751492 -352780417 -33554442 -4194315</internalNodes>
          <leafValues>
            -0.172752261 0.489718199</leafValues></_>
        <_>
          <internalNodes>
            0 -1 66 2104908463 469429246 -1281415378 -1141202982 500866492 733762411 -570682136 -1359037441</internalNodes>
          <leafValues>
            -0.337278605 0.217306286</leafValues></_>
        <_>
          <internalNodes>
            0 -1 339 -1369706713 -144940705 -945682938 -417776751 867110765 1868561083 -135676309 1991900655</internalNodes>
          <leafValues>
            -0.429570049 0.183205545</leafValues></_>
        <_>
          <internalNodes>
            0 -1 22 -1418108993 -1480953935 2122290895 -12650508 -1715473953 -41362 1945345445 -18914012</internalNodes>
          <leafValues>
            -0.0948845297 0.479094476</leafValues></_>
        <_>
          <internalNodes>
            0 -1 205 -318853460 -671125732 -2049498966 -220227589 -74585729 -164626887 1401926643 -185076186</internalNodes>
          <leafValues>
            -0.321868002 0.206543893</leafValues></_>
        <_>
          <internalNodes>
            0 -1 295 -427891858 646761227 -242546549 -753141478 -136605307 1089049887 -1479842420 1711143850</internalNodes>
          <leafValues>
            -0.34971866 0.172954991</leafValues></_>
        <_>
          <internalNodes>
            0 -1 165 1287532064 804673943 -1472208734 -1440539133 1057889300 2066344795 -1130606844 1995370190</internalNodes>
          <leafValues>
            -0.537743688 0.126273379</leafValues></_>
        <_>
          <internalNodes>
            0 -1 6 371068351 -1881517287 116023040 1709087705 872123748 2038163999 981661556 1056617713</internalNodes>
          <leafValues>
            -0.409684241 0.130171135</leafValues></_>
        <_>
          <internalNodes>
            0 -1 229 -2032425436 1948987855 -2013066578 -1132319329 -174602129 -176692955 -408804212 1151858944</internalNodes>
          <leafValues>
            -0.370440811 0.179804757</leafValues></_>
        <_>
          <internalNodes>
            0 -1 217 -1883265236 -1073758337 -1157648470 960491419 1857017247 2142765049 -524632 1973925250</internalNodes>
          <leafValues>
            -0.236094788 0.266579628</leafValues></_>
        <_>
          <internalNodes>
            0 -1 259 -950286209 -181194976 -486606295 -508323422 -822439973 -838860929 -2106163078 1081327643</internalNodes>
          <leafValues>
            -0.210839748 0.294095367</leafValues></_>
        <_>
          <internalNodes>
            0 -1 62 -424824913 -320868876 -406657042 -357667098 -283821081 -1216219713 -1159280330 -521100700</internalNodes>
          <leafValues>
            -0.311168134 0.196752459</leafValues></_>
        <_>
          <internalNodes>
            0 -1 44 -1606369518 -1275183253 -4329491 -302252043 -1107788627 -1083213955 -16974584 -67838740</internalNodes>
          <leafValues>
            -0.185949504 0.316343337</leafValues></_>
        <_>
          <internalNodes>
            0 -1 65 1237489373 1606573917 945501838 -1141973275 861502413 214902925 -1348511299 989550744</internalNodes>
          <leafValues>
            -0.269840121 0.22762771</leafValues></_>
        <_>
          <internalNodes>
            0 -1 221 -134753205 419757927 -67141834 -470778066 2129530122 -1367900297 -495153460 -286261466</internalNodes>
          <leafValues>
            -0.206617191 0.304925978</leafValues></_>
        <_>
          <internalNodes>
            0 -1 94 -1124691073 -1321226241 -503431288 -117526614 -571062581 -50333833 -557892 -185551449</internalNodes>
          <leafValues>
            -0.209656805 0.294903606</leafValues></_>
        <_>
          <internalNodes>
            0 -1 346 926754711 301870014 939240359 -1142840321 -167889460 -825999511 1258270687 1041146556</internalNodes>
          <leafValues>
            -0.196880877 0.299410075</leafValues></_>
        <_>
          <internalNodes>
            0 -1 280 1190851882 -298656022 -826909717 -408501329 387402052 1082562875 -920227251 1701699335</internalNodes>
          <leafValues>
            -0.432087928 0.141833365</leafValues></_>
        <_>
          <internalNodes>
            0 -1 4 -289500751 -1687101728 696221348 -272991632 249740989 -50495617 -2123985 -269033514</internalNodes>
          <leafValues>
            -0.190109566 0.314818949</leafValues></_>
        <_>
          <internalNodes>
            0 -1 50 2246948 1067081010 -1366064466 -1351456878 1080262517 480602565 1024681085 1020231540</internalNodes>
          <leafValues>
            -0.461268455 0.137657136</leafValues></_>
        <_>
          <internalNodes>
            0 -1 204 -1529967572 -1324124870 -105790326 211009759 1787548382 -180314247 -289324472 1418129088</internalNodes>
          <leafValues>
            -0.355476111 0.17769146</leafValues></_>
        <_>
          <internalNodes>
            0 -1 59 794593029 -546589409 -1083199750 -173166714 1853357935 -143686145 -302715088 -453564540</internalNodes>
          <leafValues>
            -0.236243665 0.257025927</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 11 -->
    <_>
      <maxWeakCount>23</maxWeakCount>
      <stageThreshold>-1.0927738</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 132 -1149239818 -134283365 -4210713 -352419850 -151011724 -34603787 -4259844 -184549378</internalNodes>
          <leafValues>
            -0.25955534 0.388754368</leafValues></_>
        <_>
          <internalNodes>
            0 -1 116 -419697349 -38030585 -828654085 2143531991 -908465705 -859715125 -496293635 -453532745</internalNodes>
          <leafValues>
            -0.291253686 0.283747524</leafValues></_>
        <_>
          <internalNodes>
            0 -1 20 2143256539 -2916390 514584298 -71389831 -1409347844 -471106 -138940451 -18175768</internalNodes>
          <leafValues>
            -0.142050639 0.46405673</leafValues></_>
        <_>
          <internalNodes>
            0 -1 334 -123865098 -74477105 495783332 -273366569 456871851 1515440675 -356606852 1962252534</internalNodes>
          <leafValues>
            -0.303836167 0.227402627</leafValues></_>
        <_>
          <internalNodes>
            0 -1 208 -387190837 790899491 -295181 -147065033 83117421 1029046077 -3684355 -1510740634</internalNodes>
          <leafValues>
            -0.220023543 0.29237622</leafValues></_>
        <_>
          <internalNodes>
            0 -1 43 -1641540300 -6439511 -21041173 -271920264 -1805242436 -268455956 -1747138772 -1146453812</internalNodes>
          <leafValues>
            -0.236835808 0.269740283</leafValues></_>
        <_>
          <internalNodes>
            0 -1 214 -671167212 -205919233 -73288 -201720069 -453677073 -25231617 -1224786020 -1594635533</internalNodes>
          <leafValues>
            -0.214517966 0.282044709</leafValues></_>
        <_>
          <internalNodes>
            0 -1 313 -136639073 -212754906 -218300681 2080340719 -1115824449 -312925300 -1310788418 -238321265</internalNodes>
          <leafValues>
            -0.145022646 0.381306231</leafValues></_>
        <_>
          <internalNodes>
            0 -1 63 -1565596276 -100868743 -537703290 -422703426 -286071857 -688741597 -19289228 -776275047</internalNodes>
          <leafValues>
            -0.246479541 0.240443304</leafValues></_>
        <_>
          <internalNodes>
            0 -1 178 381299973 699426190 -1116481185 1944485126 6502221 2094934807 -1643614328 653686274</internalNodes>
          <leafValues>
            -0.355232149 0.16985786</leafValues></_>
        <_>
          <internalNodes>
            0 -1 276 -1375863548 83096991 -1520734610 -1596003876 -1249139403 610856390 -85759484 66264869</internalNodes>
          <leafValues>
            -0.549395144 0.102111012</leafValues></_>
        <_>
          <internalNodes>
            0 -1 310 -149691397 -80659921 -16896451 -105174520 16406541 -1417793691 1416201866 -1287584978</internalNodes>
          <leafValues>
            -0.223917603 0.27020058</leafValues></_>
        <_>
          <internalNodes>
            0 -1 274 -27818683 354343904 -436259794 -420319806 1089276612 -833646337 -239085730 1291843379</internalNodes>
          <leafValues>
            -0.253259599 0.233260244</leafValues></_>
        <_>
          <internalNodes>
            0 -1 53 137235457 798173655 2029990440 1811516125 1026506589 1458219666 -41464994 2126135117</internalNodes>
          <leafValues>
            -0.374876529 0.151149586</leafValues></_>
        <_>
          <internalNodes>
            0 -1 197 -462308500 -475899329 -219346006 -1071733506 1898697267 -2069841135 -486401567 1146414180</internalNodes>
          <leafValues>
            -0.426592469 0.141412437</leafValues></_>
        <_>
          <internalNodes>
            0 -1 232 -2091603166 293559791 1237909506 -1794906014 -944028037 2038140047 -95402421 1425186668</internalNodes>
          <leafValues>
            -0.324220657 0.164447397</leafValues></_>
        <_>
          <internalNodes>
            0 -1 13 -1413818661 -550199297 -1091651667 -2105868803 -574991633 -1120949517 -268713987 -86331984</internalNodes>
          <leafValues>
            -0.1451924 0.380426764</leafValues></_>
        <_>
          <internalNodes>
            0 -1 4 -1292413684 -831627542 2147433315 -139395088 -2031927588 -50856079 796802901 -16779391</internalNodes>
          <leafValues>
            -0.21712935 0.280309886</leafValues></_>
        <_>
          <internalNodes>
            0 -1 9 46140420 54827470 -1713526365 16160003 68681964 785066931 -1666577537 2130357193</internalNodes>
          <leafValues>
            -0.36067453 0.173639968</leafValues></_>
        <_>
          <internalNodes>
            0 -1 253 1729012526 -2141073078 1074508681 -170695757 1748536199 -1999828989 584985531 -1515846462</internalNodes>
          <leafValues>
            -0.317219645 0.180306345</leafValues></_>
        <_>
          <internalNodes>
            0 -1 200 -429200092 -139461322 -527734 -205608414 -268453891 -1057488905 2126419647 -253495897</internalNodes>
          <leafValues>
            -0.19239153 0.310919851</leafValues></_>
        <_>
          <internalNodes>
            0 -1 172 -34343937 2134015223 1073626489 -609034562 232542205 -1384820780 -273208904 -573752321</internalNodes>
          <leafValues>
            -0.147132084 0.397233576</leafValues></_>
        <_>
          <internalNodes>
            0 -1 11 -1470093312 112831055 466760224 585893976 1230517897 1738439248 -1079092397 1070274292</internalNodes>
          <leafValues>
            -0.465447366 0.131121337</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 12 -->
    <_>
      <maxWeakCount>26</maxWeakCount>
      <stageThreshold>-1.05673552</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 19 -67143969 -80259137 2142699215 -184617729 -4238307 -4489238 -1076962818 -288690193</internalNodes>
          <leafValues>
            -0.136445239 0.542325556</leafValues></_>
        <_>
          <internalNodes>
            0 -1 161 -220742866 -545267905 -103290646 -2232390 -7512065 -224424131 -30018 -185073682</internalNodes>
          <leafValues>
            -0.303492635 0.205275431</leafValues></_>
        <_>
          <internalNodes>
            0 -1 317 -537395265 1539938335 -69517810 -1919289405 -544227667 -600146375 -722860484 746377200</internalNodes>
          <leafValues>
            -0.256129205 0.242009476</leafValues></_>
        <_>
          <internalNodes>
            0 -1 89 -972127378 -2133608449 -241584374 1073669226 1939290981 1407705358 1321533560 -520097978</internalNodes>
          <leafValues>
            -0.246199161 0.23764129</leafValues></_>
        <_>
          <internalNodes>
            0 -1 240 1711274537 1730869870 -88363463 -745800031 -311092003 -449809041 -422064963 -458426268</internalNodes>
          <leafValues>
            -0.2380009 0.262339264</leafValues></_>
        <_>
          <internalNodes>
            0 -1 8 -1506065794 80655186 45295 1861935508 -555536364 1066594373 -337926288 2128281595</internalNodes>
          <leafValues>
            -0.410171717 0.128650829</leafValues></_>
        <_>
          <internalNodes>
            0 -1 333 -471884897 1934561850 -1586378113 -250606448 -1043736085 -1358358479 1058111647 673972479</internalNodes>
          <leafValues>
            -0.25064078 0.232447505</leafValues></_>
        <_>
          <internalNodes>
            0 -1 84 -409276632 -321004321 -1919425504 -432364508 -138086617 -541793893 -507401728 -1327444544</internalNodes>
          <leafValues>
            -0.338579416 0.183677003</leafValues></_>
        <_>
          <internalNodes>
            0 -1 64 146170817 768620980 18683790 -1114335336 1498313132 703072933 921452025 1006582641</internalNodes>
          <leafValues>
            -0.333320796 0.18066141</leafValues></_>
        <_>
          <internalNodes>
            0 -1 48 -2466267 -1915003151 2104356843 -268846361 1442749951 -25559059 -2023579782 -5749048</internalNodes>
          <leafValues>
            -0.204682603 0.276156574</leafValues></_>
        <_>
          <internalNodes>
            0 -1 248 -189816021 -1337306307 470319155 -140789701 1905529877 -985282413 -244776595 -772303809</internalNodes>
          <leafValues>
            -0.247624651 0.229940698</leafValues></_>
        <_>
          <internalNodes>
            0 -1 55 -1185020401 400993918 1065168237 -1109067906 1936098569 -16513 803971067 -1397067868</internalNodes>
          <leafValues>
            -0.206460416 0.27307725</leafValues></_>
        <_>
          <internalNodes>
            0 -1 186 1653222404 -2095259311 -953144186 -302259092 732890905 1859688537 -571985590 1692859892</internalNodes>
          <leafValues>
            -0.407555133 0.130302534</leafValues></_>
        <_>
          <internalNodes>
            0 -1 163 -1898026496 -854347378 -265892064 -487528287 1753964984 1713538302 -202383584 573408358</internalNodes>
          <leafValues>
            -0.437922984 0.129438609</leafValues></_>
        <_>
          <internalNodes>
            0 -1 92 -192036128 811330535 -1939109520 -441272557 -660158303 554803779 -101981272 -168966485</internalNodes>
          <leafValues>
            -0.215569496 0.268717259</leafValues></_>
        <_>
          <internalNodes>
            0 -1 251 647900100 -1556053096 806584336 -1215090671 1535256617 -1004976998 983761357 1156940992</internalNodes>
          <leafValues>
            -0.339676857 0.175148234</leafValues></_>
        <_>
          <internalNodes>
            0 -1 78 -1888344832 621736156 -70966985 -1210913846 1198263869 1701169303 -40182593 -427822138</internalNodes>
          <leafValues>
            -0.287592441 0.194534793</leafValues></_>
        <_>
          <internalNodes>
            0 -1 191 -763388658 406109775 -21352533 -252543138 111617540 -302678163 -1640330023 -1128849654</internalNodes>
          <leafValues>
            -0.23232089 0.24896203</leafValues></_>
        <_>
          <internalNodes>
            0 -1 155 -934122522 552511493 -2007055514 -1450244572 1930894865 571584559 2122363172 1926170211</internalNodes>
          <leafValues>
            -0.468514353 0.113435566</leafValues></_>
        <_>
          <internalNodes>
            0 -1 343 -1057 -613860500 1592752899 -34083549 -134348852 1208249924 2009767503 1863122703</internalNodes>
          <leafValues>
            -0.18772015 0.303270936</leafValues></_>
        <_>
          <internalNodes>
            0 -1 112 -446259932 614654261 1797055390 -646913776 -1038138944 -1889932025 -872274700 -2145082332</internalNodes>
          <leafValues>
            -0.381763905 0.164410144</leafValues></_>
        <_>
          <internalNodes>
            0 -1 0 782770218 266133167 1158684843 -1415098664 -120075852 627034427 -1282346695 1069429466</internalNodes>
          <leafValues>
            -0.350881875 0.157384783</leafValues></_>
        <_>
          <internalNodes>
            0 -1 189 1021836169 765017383 1073687807 -1180882262 935399245 -1087572017 -143358018 -1459786090</internalNodes>
          <leafValues>
            -0.223432183 0.252544314</leafValues></_>
        <_>
          <internalNodes>
            0 -1 273 -1819280385 1915156322 -351697878 -1992101378 1621775103 -913835917 1083145780 1252129631</internalNodes>
          <leafValues>
            -0.24978447 0.228840321</leafValues></_>
        <_>
          <internalNodes>
            0 -1 300 667501102 -83262969 -469585774 -1826220393 867018829 -213741979 1691293081 1944326067</internalNodes>
          <leafValues>
            -0.293341607 0.19835718</leafValues></_>
        <_>
          <internalNodes>
            0 -1 159 -790876256 1087846742 -1659769170 -1242581337 -484197917 -727461790 1938272512 561951234</internalNodes>
          <leafValues>
            -0.373798668 0.153950036</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 13 -->
    <_>
      <maxWeakCount>26</maxWeakCount>
      <stageThreshold>-1.05995703</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 150 -170000385 1441876887 -164097 -742446370 1952572863 -16976028 -5459206 -69490002</internalNodes>
          <leafValues>
            -0.113636367 0.589912295</leafValues></_>
        <_>
          <internalNodes>
            0 -1 122 -403198913 -1130659789 -250380071 -607523863 623235995 -74723317 -992486945 -185077850</internalNodes>
          <leafValues>
            -0.271418512 0.254394054</leafValues></_>
        <_>
          <internalNodes>
            0 -1 7 -169872641 939196279 -1611236377 -271630467 -289966360 1341652981 -1627459844 -122241025</internalNodes>
          <leafValues>
            -0.159209073 0.369204938</leafValues></_>
        <_>
          <internalNodes>
            0 -1 99 620758508 -1185629403 -585945964 -1327460458 2005219838 -182853288 -1359281676 887364784</internalNodes>
          <leafValues>
            -0.457482874 0.119903199</leafValues></_>
        <_>
          <internalNodes>
            0 -1 262 -176161569 -948187335 -1224762265 1802735083 -939867702 -1343471771 -1275297362 -516692829</internalNodes>
          <leafValues>
            -0.104639299 0.416101903</leafValues></_>
        <_>
          <internalNodes>
            0 -1 47 -1422109263 -1174463565 -98331 -285037124 -15715078 -16777433 -2318846 -72838678</internalNodes>
          <leafValues>
            -0.218152091 0.269818276</leafValues></_>
        <_>
          <internalNodes>
            0 -1 162 -469849556 -67667970 -1090524252 -336597191 -176438033 -117440521 -269485527 -153100290</internalNodes>
          <leafValues>
            -0.22402285 0.248461306</leafValues></_>
        <_>
          <internalNodes>
            0 -1 231 -402685906 -344064386 -83916098 -1010864150 2013233147 1995833205 -297796438 -190714458</internalNodes>
          <leafValues>
            -0.214410201 0.254860908</leafValues></_>
        <_>
          <internalNodes>
            0 -1 14 -224185089 -77369604 2004645831 1990637919 -1094723877 -30983937 -1082394764 -17910532</internalNodes>
          <leafValues>
            -0.146425873 0.366643637</leafValues></_>
        <_>
          <internalNodes>
            0 -1 135 1342113670 29962715 -33199872 1784595876 43057168 1913999560 1006307900 1828679330</internalNodes>
          <leafValues>
            -0.437649667 0.127980933</leafValues></_>
        <_>
          <internalNodes>
            0 -1 79 -1057742140 -1567298901 -462377522 -269724481 51844933 608261178 -1262539800 -1031275546</internalNodes>
          <leafValues>
            -0.282497376 0.190264016</leafValues></_>
        <_>
          <internalNodes>
            0 -1 312 938019215 -146149115 1174472085 2064102862 1662667402 -901198400 71431887 313106826</internalNodes>
          <leafValues>
            -0.274262369 0.215781033</leafValues></_>
        <_>
          <internalNodes>
            0 -1 215 1660922660 -1344735341 -2135449464 -1539085094 1838738109 2144061613 1116605344 1692462978</internalNodes>
          <leafValues>
            -0.347671509 0.160563558</leafValues></_>
        <_>
          <internalNodes>
            0 -1 74 539929600 -1118571081 993762606 -1180046830 277695321 1447347331 -20189462 -470296509</internalNodes>
          <leafValues>
            -0.24978523 0.228311375</leafValues></_>
        <_>
          <internalNodes>
            0 -1 219 -850133009 666599564 -800357201 -1211415742 1296634316 -1404859929 -1518345372 -1598821564</internalNodes>
          <leafValues>
            -0.239729628 0.241489321</leafValues></_>
        <_>
          <internalNodes>
            0 -1 105 -727467698 -1829273745 1056784382 966786592 1723756349 -1351647243 -322984213 -1024215114</internalNodes>
          <leafValues>
            -0.191262394 0.308496952</leafValues></_>
        <_>
          <internalNodes>
            0 -1 118 -471030323 965758542 -2130509360 -216291623 1754630580 -575630855 -941536836 -191500864</internalNodes>
          <leafValues>
            -0.231641263 0.244759426</leafValues></_>
        <_>
          <internalNodes>
            0 -1 46 -2082323632 -1579301322 -137703392 -271924004 457382424 -1853673429 -4253430 1311561894</internalNodes>
          <leafValues>
            -0.377091378 0.15751639</leafValues></_>
        <_>
          <internalNodes>
            0 -1 311 -1714454488 688310528 437862893 286433691 -1040121394 160055554 -310180706 866985608</internalNodes>
          <leafValues>
            -0.286082417 0.181395575</leafValues></_>
        <_>
          <internalNodes>
            0 -1 23 490540676 -69684348 1060441768 -171438667 -1174528518 1536342008 2087579530 -16924</internalNodes>
          <leafValues>
            -0.150819868 0.350070477</leafValues></_>
        <_>
          <internalNodes>
            0 -1 153 789979174 -2006285112 759645734 -2017466277 1890613077 346111347 2004474680 1727516130</internalNodes>
          <leafValues>
            -0.398630172 0.139772102</leafValues></_>
        <_>
          <internalNodes>
            0 -1 96 -808382476 -1087904609 -1194262000 -1277237952 -527203935 -644619103 -1009612572 -189420060</internalNodes>
          <leafValues>
            -0.237478539 0.231812298</leafValues></_>
        <_>
          <internalNodes>
            0 -1 335 -1743433473 -1625353469 282382276 -341897316 -1960140645 77629840 -108153317 361105974</internalNodes>
          <leafValues>
            -0.349698544 0.162881538</leafValues></_>
        <_>
          <internalNodes>
            0 -1 126 -1058820850 -1719488237 -1190655232 -1152208229 -1304215376 -1358778210 688980767 -520682089</internalNodes>
          <leafValues>
            -0.232990161 0.257364869</leafValues></_>
        <_>
          <internalNodes>
            0 -1 31 -1473246062 -182622028 -89346450 -61193140 -1097804054 -386763427 -1754888232 -1779399016</internalNodes>
          <leafValues>
            -0.217201248 0.298398465</leafValues></_>
        <_>
          <internalNodes>
            0 -1 244 -67122353 -147981018 -268960026 -1174678350 -1745406515 -537496265 1685718252 -664420313</internalNodes>
          <leafValues>
            -0.158385187 0.364608318</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 14 -->
    <_>
      <maxWeakCount>26</maxWeakCount>
      <stageThreshold>-0.995821178</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 149 -672007169 -46273035 -581649 -1178685524 1962171804 -101334563 -841015924 -6312530</internalNodes>
          <leafValues>
            -0.147186145 0.470951796</leafValues></_>
        <_>
          <internalNodes>
            0 -1 261 1640476655 2105647423 -721171839 -180811985 -1042642594 -318207733 1682868719 1076085506</internalNodes>
          <leafValues>
            -0.356624395 0.149552345</leafValues></_>
        <_>
          <internalNodes>
            0 -1 314 -82000130 -582021034 408436974 -292013602 -384967940 -314546082 -578299537 1706526928</internalNodes>
          <leafValues>
            -0.289699644 0.195578352</leafValues></_>
        <_>
          <internalNodes>
            0 -1 113 635449136 1186296849 1385219226 -620533711 -502832895 -951341933 -259373400 -1067403200</internalNodes>
          <leafValues>
            -0.395615518 0.126833946</leafValues></_>
        <_>
          <internalNodes>
            0 -1 329 1375706623 -749761502 -84037893 300395711 1576852893 -1107020295 469736637 233801947</internalNodes>
          <leafValues>
            -0.151849478 0.320819348</leafValues></_>
        <_>
          <internalNodes>
            0 -1 291 -208683250 -253069937 -757100810 -483228222 1923827043 1644388397 -230718785 -220860481</internalNodes>
          <leafValues>
            -0.234217197 0.237635091</leafValues></_>
        <_>
          <internalNodes>
            0 -1 3 61567282 -1560662608 1056652873 -541507 -1023705379 -319553673 -169353228 -45</internalNodes>
          <leafValues>
            -0.161951333 0.321737826</leafValues></_>
        <_>
          <internalNodes>
            0 -1 131 -1880778842 522330625 1891573184 -1357671127 978998776 -1712259029 984607804 1685576702</internalNodes>
          <leafValues>
            -0.351151019 0.141745299</leafValues></_>
        <_>
          <internalNodes>
            0 -1 182 -678837468 -557624560 -1868979794 -1567882404 -310208011 -205728381 -654499292 1620110016</internalNodes>
          <leafValues>
            -0.419668466 0.136774197</leafValues></_>
        <_>
          <internalNodes>
            0 -1 57 -1473083613 565433630 478926715 -202423089 554787175 538677343 1067707325 -33554569</internalNodes>
          <leafValues>
            -0.213744447 0.243974194</leafValues></_>
        <_>
          <internalNodes>
            0 -1 42 582646856 -618914984 1500902637 -1041625001 -1291442706 -135522116 -85216408 1535417544</internalNodes>
          <leafValues>
            -0.297432274 0.165863052</leafValues></_>
        <_>
          <internalNodes>
            0 -1 260 -42609153 1001094019 -16826646 -541478998 -960530164 -1101613284 -1518361574 841195579</internalNodes>
          <leafValues>
            -0.167165875 0.288095236</leafValues></_>
        <_>
          <internalNodes>
            0 -1 192 633804363 -2122298045 923568903 1037238605 1401815884 503621002 537546116 1052716834</internalNodes>
          <leafValues>
            -0.29864645 0.16875495</leafValues></_>
        <_>
          <internalNodes>
            0 -1 151 -706221585 624968731 227489447 -1887428338 1413520251 -1415425014 1034625588 714837546</internalNodes>
          <leafValues>
            -0.243485615 0.212143525</leafValues></_>
        <_>
          <internalNodes>
            0 -1 36 -87253212 -543785742 -43303410 -75985317 -1547408900 -2099890242 -1364201768 -90531348</internalNodes>
          <leafValues>
            -0.14314723 0.361599773</leafValues></_>
        <_>
          <internalNodes>
            0 -1 168 -308853236 572180835 -786939898 -2108295808 1393105656 1073474272 -522886900 1677457770</internalNodes>
          <leafValues>
            -0.406057984 0.128774181</leafValues></_>
        <_>
          <internalNodes>
            0 -1 34 -1038088624 -182973212 -1879412870 -89584408 -1221171460 -45319179 -675531073 -1131883904</internalNodes>
          <leafValues>
            -0.182532638 0.287721872</leafValues></_>
        <_>
          <internalNodes>
            0 -1 158 -14294240 -2133312263 -42019934 -1161127470 591634581 553509866 -278816728 1959488429</internalNodes>
          <leafValues>
            -0.340906888 0.163448676</leafValues></_>
        <_>
          <internalNodes>
            0 -1 45 -1599173595 -1818476142 -1476189178 -921374584 -1590720858 -794886064 -1682412796 1937832928</internalNodes>
          <leafValues>
            -0.335060418 0.150545329</leafValues></_>
        <_>
          <internalNodes>
            0 -1 16 -461406593 1576783759 -562039193 -49155 -134380060 -587770018 -704731400 -88348929</internalNodes>
          <leafValues>
            -0.10495548 0.487396628</leafValues></_>
        <_>
          <internalNodes>
            0 -1 72 -1376637668 -1315941574 -1829915779 -24011397 -421118020 -259964534 -67373148 -1330639690</internalNodes>
          <leafValues>
            -0.245940223 0.212267175</leafValues></_>
        <_>
          <internalNodes>
            0 -1 160 775882536 -45180329 -447700190 1243009260 -751060056 857627034 978573674 1150319216</internalNodes>
          <leafValues>
            -0.422302067 0.122829817</leafValues></_>
        <_>
          <internalNodes>
            0 -1 106 -101732358 604618229 917911212 -168824933 -269337097 619282239 -134304638 -330055722</internalNodes>
          <leafValues>
            -0.185269386 0.291564554</leafValues></_>
        <_>
          <internalNodes>
            0 -1 4 -338166374 1005506146 -318784657 -68420880 1190051311 -293634053 -1344358433 -16777227</internalNodes>
          <leafValues>
            -0.134114355 0.400675535</leafValues></_>
        <_>
          <internalNodes>
            0 -1 272 -1498632474 831349786 -1055648566 -1513668350 1386817933 2043715968 -762017946 1911755462</internalNodes>
          <leafValues>
            -0.319292039 0.174661502</leafValues></_>
        <_>
          <internalNodes>
            0 -1 211 2046201252 -188067525 1658350763 977065679 -242019135 -1878816253 -521310147 1680142304</internalNodes>
          <leafValues>
            -0.362974435 0.149498761</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 15 -->
    <_>
      <maxWeakCount>30</maxWeakCount>
      <stageThreshold>-1.22659934</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 138 -6291457 462028703 -110101001 -13631873 -570507521 -1074790456 -6449256 -4458325</internalNodes>
          <leafValues>
            -0.0915714502 0.644897938</leafValues></_>
        <_>
          <internalNodes>
            0 -1 5 -12849153 -201330755 -12583003 -10559500 -25448449 -5121 -543162369 -84214315</internalNodes>
          <leafValues>
            -0.204487249 0.414544761</leafValues></_>
        <_>
          <internalNodes>
            0 -1 326 1447734095 -1819172792 -1056024711 1058554247 93487498 -107665400 -955575623 992154129</internalNodes>
          <leafValues>
            -0.242060989 0.21189262</leafValues></_>
        <_>
          <internalNodes>
            0 -1 119 -426514890 152744019 -1316448014 -1706670246 -964507153 -324935653 -825775384 -529218044</internalNodes>
          <leafValues>
            -0.27718091 0.181464821</leafValues></_>
        <_>
          <internalNodes>
            0 -1 2 71443712 409146624 9645291 -309378813 421557071 -268197854 1034943293 2080352612</internalNodes>
          <leafValues>
            -0.324431479 0.17254211</leafValues></_>
        <_>
          <internalNodes>
            0 -1 38 -1970219888 -67291532 -1090537617 -349389097 -447312228 -1308852497 -292365091 -24637240</internalNodes>
          <leafValues>
            -0.159844548 0.314067721</leafValues></_>
        <_>
          <internalNodes>
            0 -1 233 1727770489 -1281368809 -1828486872 -6239990 -549888209 2104477884 -1270095697 1961350051</internalNodes>
          <leafValues>
            -0.224334821 0.226447105</leafValues></_>
        <_>
          <internalNodes>
            0 -1 179 1465905447 1367244709 -18382921 2104622939 1047686796 -876663690 -293601363 -353370133</internalNodes>
          <leafValues>
            -0.111981675 0.380682856</leafValues></_>
        <_>
          <internalNodes>
            0 -1 171 -826278465 2142977727 -1384173706 -1145249930 -440402499 -1904910339 -1880152276 -1074307765</internalNodes>
          <leafValues>
            -0.142753646 0.346971393</leafValues></_>
        <_>
          <internalNodes>
            0 -1 121 -292476885 1617133158 1593835491 -67912009 -860518409 -539492481 -424159233 -50883418</internalNodes>
          <leafValues>
            -0.180148974 0.285172313</leafValues></_>
        <_>
          <internalNodes>
            0 -1 315 -1721995324 -346909360 437785824 -1591917289 1117403230 138447396 -1262962113 1364532874</internalNodes>
          <leafValues>
            -0.44884041 0.0985478014</leafValues></_>
        <_>
          <internalNodes>
            0 -1 10 381748764 2079882920 514273063 -1177037409 -2009760325 -127379986 -2232965 -607473714</internalNodes>
          <leafValues>
            -0.145819545 0.341817856</leafValues></_>
        <_>
          <internalNodes>
            0 -1 188 -1397469876 669427330 -714816210 -1501393820 -147923985 1441843219 1003126373 1722512176</internalNodes>
          <leafValues>
            -0.466351926 0.104652606</leafValues></_>
        <_>
          <internalNodes>
            0 -1 70 -592990643 99544042 -1610631271 -75501857 -1880307777 938473342 -151257380 -55576389</internalNodes>
          <leafValues>
            -0.128040493 0.384269804</leafValues></_>
        <_>
          <internalNodes>
            0 -1 73 544744996 1498813214 -1990086176 -1194716283 904559146 -276657960 -309954432 606115840</internalNodes>
          <leafValues>
            -0.391588241 0.121199481</leafValues></_>
        <_>
          <internalNodes>
            0 -1 28 663850860 -574291970 -1108033539 -637934357 1660280255 -405633028 -176888148 -122680444</internalNodes>
          <leafValues>
            -0.138190597 0.347250253</leafValues></_>
        <_>
          <internalNodes>
            0 -1 154 650909256 -2073925469 261192267 1437622763 -788412416 148578663 961778236 803057467</internalNodes>
          <leafValues>
            -0.32788083 0.154550865</leafValues></_>
        <_>
          <internalNodes>
            0 -1 258 -414720193 -208895608 -1878915233 903446935 -963999741 -834666387 -359263127 -533069533</internalNodes>
          <leafValues>
            -0.245378613 0.213272944</leafValues></_>
        <_>
          <internalNodes>
            0 -1 157 -166671700 -459343169 -1040402774 1619140866 1701123924 1899338975 -1946463755 661741158</internalNodes>
          <leafValues>
            -0.395652771 0.126072794</leafValues></_>
        <_>
          <internalNodes>
            0 -1 277 -1567413208 797265025 177399970 -836234044 -880187124 2031190024 543877733 1992996944</internalNodes>
          <leafValues>
            -0.524460256 0.0994262099</leafValues></_>
        <_>
          <internalNodes>
            0 -1 306 344702287 -1678393473 -268505097 -1262655582 -411783740 -897578624 100388346 -1014431523</internalNodes>
          <leafValues>
            -0.201849103 0.254802525</leafValues></_>
        <_>
          <internalNodes>
            0 -1 81 -421214428 -194134055 1073311602 -144691281 -1267294738 -555434017 -537395228 2005111778</internalNodes>
          <leafValues>
            -0.212592229 0.235689595</leafValues></_>
        <_>
          <internalNodes>
            0 -1 17 744984344 -1255743871 -1214501755 -1352944905 1219087668 2128409974 -1107908609 -2381065</internalNodes>
          <leafValues>
            -0.177851215 0.29473716</leafValues></_>
        <_>
          <internalNodes>
            0 -1 29 -1738272820 -668992014 -159483998 -237575 -1611270689 -2032687107 902229489 -1280949004</internalNodes>
          <leafValues>
            -0.160274476 0.313787818</leafValues></_>
        <_>
          <internalNodes>
            0 -1 71 785912624 -704797511 -786527250 -1806301770 920550393 -1089418960 -873353040 305397920</internalNodes>
          <leafValues>
            -0.352154225 0.153471798</leafValues></_>
        <_>
          <internalNodes>
            0 -1 18 1611664486 -1936218862 385355045 -301640139 -794419713 1854458507 1808504958 -1075866886</internalNodes>
          <leafValues>
            -0.222655028 0.235094294</leafValues></_>
        <_>
          <internalNodes>
            0 -1 173 -111419683 1906338879 -1895874882 -1083256935 199708410 -1136855177 1841042925 -1395690018</internalNodes>
          <leafValues>
            -0.157983765 0.337285072</leafValues></_>
        <_>
          <internalNodes>
            0 -1 325 670508607 -12845074 -1291869971 -1289505173 2013214664 -873136306 -436780769 971844393</internalNodes>
          <leafValues>
            -0.198546112 0.269436628</leafValues></_>
        <_>
          <internalNodes>
            0 -1 101 -9427075 -1124204683 -17842244 -1124519946 -67 -25239618 -588878411 -181022811</internalNodes>
          <leafValues>
            -0.21401307 0.26313895</leafValues></_>
        <_>
          <internalNodes>
            0 -1 14 -1695541911 -266909552 -504258303 115267667 990236825 1571029177 -652517004 1779081716</internalNodes>
          <leafValues>
            -0.367221624 0.156576887</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 16 -->
    <_>
      <maxWeakCount>29</maxWeakCount>
      <stageThreshold>-1.03964663</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 320 -167774209 -3276809 -53313 -542126105 -1082130949 -599707763 -252210262 -45302198</internalNodes>
          <leafValues>
            -0.11412552 0.518181801</leafValues></_>
        <_>
          <internalNodes>
            0 -1 115 1739500879 1764601867 17010803 -170036461 -955020850 -316440445 -141696261 -456929806</internalNodes>
          <leafValues>
            -0.299397469 0.187625244</leafValues></_>
        <_>
          <internalNodes>
            0 -1 129 -891599618 -1369790014 1577259982 785832924 838958028 615762323 155936560 1703132563</internalNodes>
          <leafValues>
            -0.435047865 0.114258006</leafValues></_>
        <_>
          <internalNodes>
            0 -1 247 1687021690 -483741920 -21959 -1275999057 -974672419 -916094978 -419461682 -491552458</internalNodes>
          <leafValues>
            -0.168151885 0.284455091</leafValues></_>
        <_>
          <internalNodes>
            0 -1 21 149868919 -1218129608 -277099347 -268767266 -1076904262 -29430604 -1346877953 -67489408</internalNodes>
          <leafValues>
            -0.196272284 0.260288924</leafValues></_>
        <_>
          <internalNodes>
            0 -1 266 -1160128520 692097039 2097716135 1142855004 -2111618752 403771553 -799872196 1949483118</internalNodes>
          <leafValues>
            -0.391126901 0.111586832</leafValues></_>
        <_>
          <internalNodes>
            0 -1 33 -1460654760 -38940894 -303228942 -16095268 -500037988 -293699594 -1103169861 -216363848</internalNodes>
          <leafValues>
            -0.110315152 0.35050261</leafValues></_>
        <_>
          <internalNodes>
            0 -1 145 -289429489 -114184345 -5530193 -416179721 389664751 1010694141 1844137215 -68224346</internalNodes>
          <leafValues>
            -0.15017873 0.329517156</leafValues></_>
        <_>
          <internalNodes>
            0 -1 226 -168829455 -2123122897 -285266190 -1276465881 -539634571 1710737223 -1479058180 -169873921</internalNodes>
          <leafValues>
            -0.179745689 0.270558476</leafValues></_>
        <_>
          <internalNodes>
            0 -1 183 1736421006 1911504511 -1477532758 -131731481 -545851462 -1249910787 -354951450 1732500431</internalNodes>
          <leafValues>
            -0.190601394 0.250970721</leafValues></_>
        <_>
          <internalNodes>
            0 -1 27 84416108 -665803615 -230556187 1966479708 954376514 -1035424594 274528936 1006382264</internalNodes>
          <leafValues>
            -0.260556638 0.179189444</leafValues></_>
        <_>
          <internalNodes>
            0 -1 287 -1544078009 -1402436203 1633935843 -1946431093 284932379 1082510101 -368477658 -286297810</internalNodes>
          <leafValues>
            -0.223135397 0.216066152</leafValues></_>
        <_>
          <internalNodes>
            0 -1 350 1997208365 -1089896168 420485515 186188218 -1566600290 -1173878520 1744897979 860103177</internalNodes>
          <leafValues>
            -0.268579125 0.185086429</leafValues></_>
        <_>
          <internalNodes>
            0 -1 143 1084460360 -1857954830 809586817 1700180696 1565917389 461729821 -1122818816 1543035105</internalNodes>
          <leafValues>
            -0.344794005 0.130236194</leafValues></_>
        <_>
          <internalNodes>
            0 -1 139 -463033718 -247878406 431242210 -1375786023 538973872 -591999371 745582584 -38029399</internalNodes>
          <leafValues>
            -0.17759569 0.276654929</leafValues></_>
        <_>
          <internalNodes>
            0 -1 318 -187209486 -2132229497 424247612 -1973746430 -1862047480 201362465 940154931 1057854863</internalNodes>
          <leafValues>
            -0.286175787 0.174091399</leafValues></_>
        <_>
          <internalNodes>
            0 -1 80 -167772536 -1802651708 -429806162 -1007243282 2127899636 32896767 -541121030 -721421405</internalNodes>
          <leafValues>
            -0.190494657 0.251756102</leafValues></_>
        <_>
          <internalNodes>
            0 -1 220 -210166683 -1826207425 -780053081 1590081306 101387015 159402028 734922985 1056358180</internalNodes>
          <leafValues>
            -0.26386103 0.184745446</leafValues></_>
        <_>
          <internalNodes>
            0 -1 30 449857748 -1281056472 -151184368 -139657238 -1805082692 -495964676 -4929872 -199128906</internalNodes>
          <leafValues>
            -0.179941565 0.271490693</leafValues></_>
        <_>
          <internalNodes>
            0 -1 164 747506468 73991248 -268368348 781403031 1777154604 968284270 2026380288 77505506</internalNodes>
          <leafValues>
            -0.547088504 0.0959267318</leafValues></_>
        <_>
          <internalNodes>
            0 -1 281 1724303905 2132406304 -1005498266 1677551232 1590493929 2139786167 -284530305 1978264042</internalNodes>
          <leafValues>
            -0.255978286 0.187987298</leafValues></_>
        <_>
          <internalNodes>
            0 -1 319 -453774622 -1902554564 -1056940969 -1084939834 160026696 1555606060 42478154 391347535</internalNodes>
          <leafValues>
            -0.295620948 0.168090522</leafValues></_>
        <_>
          <internalNodes>
            0 -1 170 -1494580506 59284896 -1342234705 -88334729 100542397 -1913030706 1006603452 -1079548465</internalNodes>
          <leafValues>
            -0.197447568 0.26517722</leafValues></_>
        <_>
          <internalNodes>
            0 -1 344 890977278 -1852779026 -2142172950 2115539402 1612653836 1170532896 1329932772 71329760</internalNodes>
          <leafValues>
            -0.38415575 0.132640243</leafValues></_>
        <_>
          <internalNodes>
            0 -1 60 -300021988 -623454968 -1657634930 -402644896 -1635604640 -1877441910 -962094336 336595504</internalNodes>
          <leafValues>
            -0.456081688 0.0997430086</leafValues></_>
        <_>
          <internalNodes>
            0 -1 54 259271682 478978307 -682855457 -77839716 314779424 394856874 -375656082 -3697357</internalNodes>
          <leafValues>
            -0.245049611 0.197111249</leafValues></_>
        <_>
          <internalNodes>
            0 -1 120 320091961 800491779 -1591504525 1024496439 8405871 1203980674 273960926 -1235182605</internalNodes>
          <leafValues>
            -0.269150853 0.186446756</leafValues></_>
        <_>
          <internalNodes>
            0 -1 52 -1849014392 1328682901 1092724299 1691124748 2065316174 1175165492 -2102755539 247997880</internalNodes>
          <leafValues>
            -0.40773046 0.119910941</leafValues></_>
        <_>
          <internalNodes>
            0 -1 236 -692846866 -257450073 -270549189 901709635 618415533 -852639881 -302029073 2021127975</internalNodes>
          <leafValues>
            -0.179132655 0.269126475</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 17 -->
    <_>
      <maxWeakCount>33</maxWeakCount>
      <stageThreshold>-1.14035833</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 25 -1661064016 -1313178120 363764413 -209055764 -1234088036 -1888911363 1072750267 -90141284</internalNodes>
          <leafValues>
            -0.182022467 0.393919587</leafValues></_>
        <_>
          <internalNodes>
            0 -1 8 -151266689 -9521165 1860807911 -160170019 -59134384 -1342212747 -17041702 -86258210</internalNodes>
          <leafValues>
            -0.252044231 0.2771945</leafValues></_>
        <_>
          <internalNodes>
            0 -1 252 1644421190 -799859690 -125777843 -1043344861 -1031762663 -1723690422 580370591 -1070562749</internalNodes>
          <leafValues>
            -0.270452231 0.185093015</leafValues></_>
        <_>
          <internalNodes>
            0 -1 206 2086382596 -1075494877 356630625 -1159996269 1175000730 1856752538 -930134006 1691614958</internalNodes>
          <leafValues>
            -0.248298272 0.189604968</leafValues></_>
        <_>
          <internalNodes>
            0 -1 12 -1610614758 -97992784 -881070359 -67717164 -1347457540 -1708163073 -1073807500 -9964106</internalNodes>
          <leafValues>
            -0.137812898 0.317919642</leafValues></_>
        <_>
          <internalNodes>
            0 -1 1 1011358235 -651489483 1291209675 -817889799 -1686778675 -537561835 -375464709 -7356449</internalNodes>
          <leafValues>
            -0.127238631 0.387041718</leafValues></_>
        <_>
          <internalNodes>
            0 -1 32 431495741 -203665432 -542326826 -1688461672 871652785 -410142740 -1095975272 -1684665167</internalNodes>
          <leafValues>
            -0.170906708 0.279709041</leafValues></_>
        <_>
          <internalNodes>
            0 -1 196 1807281508 -23428227 -227105908 870248600 -2088002827 -1673936290 2004315380 -169886868</internalNodes>
          <leafValues>
            -0.272988647 0.172232658</leafValues></_>
        <_>
          <internalNodes>
            0 -1 340 -864474817 2044545193 -2130458359 662651297 -2087011589 774015120 277403677 1013958659</internalNodes>
          <leafValues>
            -0.235862002 0.215907007</leafValues></_>
        <_>
          <internalNodes>
            0 -1 177 1723857327 596334675 -700342029 1557362310 105449853 965271564 1756538349 1996356198</internalNodes>
          <leafValues>
            -0.242063627 0.193914995</leafValues></_>
        <_>
          <internalNodes>
            0 -1 110 -239229106 -655103180 -17387548 -1120354393 787821993 1551198206 16066287 1887930914</internalNodes>
          <leafValues>
            -0.188721702 0.251505435</leafValues></_>
        <_>
          <internalNodes>
            0 -1 330 679172779 -1820147411 -214273 2074298863 905768430 -1989315335 -1384796241 423342780</internalNodes>
          <leafValues>
            -0.19578141 0.238427028</leafValues></_>
        <_>
          <internalNodes>
            0 -1 148 214091468 964314651 -2133456382 1830222558 108629132 201352088 -1064774802 1878509734</internalNodes>
          <leafValues>
            -0.262140542 0.172316492</leafValues></_>
        <_>
          <internalNodes>
            0 -1 114 -2072474364 -467611249 -1743401773 1940095832 1084244119 -872181093 -1805715430 -119527388</internalNodes>
          <leafValues>
            -0.315471351 0.157585263</leafValues></_>
        <_>
          <internalNodes>
            0 -1 15 -312915757 334004154 1979165450 -560302608 1014758555 -8423425 1063188080 -50678290</internalNodes>
          <leafValues>
            -0.183627412 0.278081238</leafValues></_>
        <_>
          <internalNodes>
            0 -1 24 -1912499484 -1884273640 -636727255 -1314352878 188948648 -1907801941 1669562844 1005257456</internalNodes>
          <leafValues>
            -0.22714147 0.212950423</leafValues></_>
        <_>
          <internalNodes>
            0 -1 156 -1880621276 1289017158 660793612 -2134226462 -1508838585 1431011844 202596913 31627030</internalNodes>
          <leafValues>
            -0.501880407 0.0812752172</leafValues></_>
        <_>
          <internalNodes>
            0 -1 37 847273520 -773959820 -562702353 -201515790 -373639988 -1929515137 -851902530 -1199917776</internalNodes>
          <leafValues>
            -0.148924053 0.311196268</leafValues></_>
        <_>
          <internalNodes>
            0 -1 146 -648562686 822936066 -1321199517 -351994721 1886352828 218253384 1793252172 1448738350</internalNodes>
          <leafValues>
            -0.258418322 0.178747267</leafValues></_>
        <_>
          <internalNodes>
            0 -1 104 -256524844 816000820 -806360132 1491709643 1282942966 97902454 -33690373 1952425639</internalNodes>
          <leafValues>
            -0.192072034 0.243447036</leafValues></_>
        <_>
          <internalNodes>
            0 -1 216 112731912 -473936062 -1324208600 106602898 -1530368197 468814475 -1644083968 552753526</internalNodes>
          <leafValues>
            -0.508317053 0.087731488</leafValues></_>
        <_>
          <internalNodes>
            0 -1 26 -287269984 -1937834184 -1016088991 -1824826275 -189006417 -2055373001 1336313274 -1293430356</internalNodes>
          <leafValues>
            -0.145036742 0.317233711</leafValues></_>
        <_>
          <internalNodes>
            0 -1 279 1491055975 -844874570 -1656536356 903190786 990609437 1001155881 917055760 744992587</internalNodes>
          <leafValues>
            -0.232795015 0.200886697</leafValues></_>
        <_>
          <internalNodes>
            0 -1 35 -2038412656 -1845998584 -89145423 -176800644 -2020276408 -1675302532 -21515014 -1767881572</internalNodes>
          <leafValues>
            -0.182258427 0.262371063</leafValues></_>
        <_>
          <internalNodes>
            0 -1 152 -219677189 -202498066 -537970007 -1075862166 488626431 -1084604418 -1379965767 -271879393</internalNodes>
          <leafValues>
            -0.108095132 0.443824738</leafValues></_>
        <_>
          <internalNodes>
            0 -1 0 -1383134982 -1611786181 -332649622 -907571491 1608963090 -1495417475 -517596610 -69570918</internalNodes>
          <leafValues>
            -0.186676711 0.257100612</leafValues></_>
        <_>
          <internalNodes>
            0 -1 328 -676386819 2142170474 1811693567 1520010037 1876787599 -1163106299 -16781314 -1961142390</internalNodes>
          <leafValues>
            -0.126961514 0.366021574</leafValues></_>
        <_>
          <internalNodes>
            0 -1 39 729606418 -1852436477 -1982693056 1711021185 -1699714392 -1476777967 -1740444122 -152385440</internalNodes>
          <leafValues>
            -0.230622664 0.208714738</leafValues></_>
        <_>
          <internalNodes>
            0 -1 58 -716956152 -2109668010 -2011065203 2037608576 -1857780780 -1919746031 1628607039 326697102</internalNodes>
          <leafValues>
            -0.27491948 0.174294025</leafValues></_>
        <_>
          <internalNodes>
            0 -1 324 244872034 -1960132594 818301 -833290006 1242047432 1259503627 -1568598075 1129345809</internalNodes>
          <leafValues>
            -0.371157467 0.131594166</leafValues></_>
        <_>
          <internalNodes>
            0 -1 83 -571805930 -121058214 1913205764 -1739032175 -1914387885 -1524596199 -30996348 271583840</internalNodes>
          <leafValues>
            -0.33398217 0.137927234</leafValues></_>
        <_>
          <internalNodes>
            0 -1 256 1878732077 -385691186 -452915117 2009288714 -393497277 -1447903215 1371785563 1109624711</internalNodes>
          <leafValues>
            -0.229569867 0.222654864</leafValues></_>
        <_>
          <internalNodes>
            0 -1 67 -733932403 871361791 2082240367 -704939155 226973135 1045871997 -1241555077 -806886233</internalNodes>
          <leafValues>
            -0.161424294 0.312608957</leafValues></_>
      </weakClassifiers></_>
  </stages>
  <features>
    <_>
      <rect>
        0 0 1 1</rect></_>
    <_>
      <rect>
        1 0 1 1</rect></_>
    <_>
      <rect>
        3 0 1 1</rect></_>
    <_>
      <rect>
        4 0 1 1</rect></_>
    <_>
      <rect>
        5 0 1 1</rect></_>
    <_>
      <rect>
        6 0 1 1</rect></_>
    <_>
      <rect>
        7 0 1 1</rect></_>
    <_>
      <rect>
        8 0 1 1</rect></_>
    <_>
      <rect>
        9 0 1 1</rect></_>
    <_>
      <rect>
        10 0 1 1</rect></_>
    <_>
      <rect>
        12 0 1 1</rect></_>
    <_>
      <rect>
        13 0 1 1</rect></_>
    <_>
      <rect>
        4 1 1 1</rect></_>
    <_>
      <rect>
        6 1 1 1</rect></_>
    <_>
      <rect>
        7 1 1 1</rect></_>
    <_>
      <rect>
        8 1 1 1</rect></_>
    <_>
      <rect>
        9 1 1 1</rect></_>
    <_>
      <rect>
        0 2 1 1</rect></_>
    <_>
      <rect>
        13 2 1 1</rect></_>
    <_>
      <rect>
        5 3 1 1</rect></_>
    <_>
      <rect>
        6 3 1 1</rect></_>
    <_>
      <rect>
        7 3 1 1</rect></_>
    <_>
      <rect>
        8 3 1 1</rect></_>
    <_>
      <rect>
        3 5 1 1</rect></_>
    <_>
      <rect>
        4 5 1 1</rect></_>
    <_>
      <rect>
        8 5 1 1</rect></_>
    <_>
      <rect>
        1 8 1 1</rect></_>
    <_>
      <rect>
        8 16 1 1</rect></_>
    <_>
      <rect>
        8 19 1 1</rect></_>
    <_>
      <rect>
        6 25 1 1</rect></_>
    <_>
      <rect>
        13 25 1 1</rect></_>
    <_>
      <rect>
        12 28 1 1</rect></_>
    <_>
      <rect>
        0 29 1 1</rect></_>
    <_>
      <rect>
        12 30 1 1</rect></_>
    <_>
      <rect>
        13 31 1 1</rect></_>
    <_>
      <rect>
        0 32 1 1</rect></_>
    <_>
      <rect>
        7 34 1 1</rect></_>
    <_>
      <rect>
        13 34 1 1</rect></_>
    <_>
      <rect>
        0 35 1 1</rect></_>
    <_>
      <rect>
        2 36 1 1</rect></_>
    <_>
      <rect>
        11 36 1 1</rect></_>
    <_>
      <rect>
        13 36 1 1</rect></_>
    <_>
      <rect>
        0 37 1 1</rect></_>
    <_>
      <rect>
        1 37 1 1</rect></_>
    <_>
      <rect>
        2 37 1 1</rect></_>
    <_>
      <rect>
        6 37 1 1</rect></_>
    <_>
      <rect>
        8 37 1 1</rect></_>
    <_>
      <rect>
        12 37 1 1</rect></_>
    <_>
      <rect>
        13 37 1 1</rect></_>
    <_>
      <rect>
        1 0 1 2</rect></_>
    <_>
      <rect>
        4 0 1 2</rect></_>
    <_>
      <rect>
        5 0 1 2</rect></_>
    <_>
      <rect>
        6 0 1 2</rect></_>
    <_>
      <rect>
        12 0 1 2</rect></_>
    <_>
      <rect>
        0 4 1 2</rect></_>
    <_>
      <rect>
        9 4 1 2</rect></_>
    <_>
      <rect>
        12 4 1 2</rect></_>
    <_>
      <rect>
        0 5 1 2</rect></_>
    <_>
      <rect>
        7 11 1 2</rect></_>
    <_>
      <rect>
        8 18 1 2</rect></_>
    <_>
      <rect>
        10 27 1 2</rect></_>
    <_>
      <rect>
        7 28 1 2</rect></_>
    <_>
      <rect>
        9 30 1 2</rect></_>
    <_>
      <rect>
        6 33 1 2</rect></_>
    <_>
      <rect>
        4 0 1 3</rect></_>
    <_>
      <rect>
        5 0 1 3</rect></_>
    <_>
      <rect>
        9 0 1 3</rect></_>
    <_>
      <rect>
        11 0 1 3</rect></_>
    <_>
      <rect>
        13 1 1 3</rect></_>
    <_>
      <rect>
        6 2 1 3</rect></_>
    <_>
      <rect>
        13 2 1 3</rect></_>
    <_>
      <rect>
        0 22 1 3</rect></_>
    <_>
      <rect>
        0 26 1 3</rect></_>
    <_>
      <rect>
        1 30 1 3</rect></_>
    <_>
      <rect>
        0 0 1 4</rect></_>
    <_>
      <rect>
        5 1 1 4</rect></_>
    <_>
      <rect>
        7 1 1 4</rect></_>
    <_>
      <rect>
        0 3 1 4</rect></_>
    <_>
      <rect>
        13 3 1 4</rect></_>
    <_>
      <rect>
        0 12 1 4</rect></_>
    <_>
      <rect>
        13 15 1 4</rect></_>
    <_>
      <rect>
        7 17 1 4</rect></_>
    <_>
      <rect>
        8 22 1 4</rect></_>
    <_>
      <rect>
        2 23 1 4</rect></_>
    <_>
      <rect>
        4 25 1 4</rect></_>
    <_>
      <rect>
        6 0 1 5</rect></_>
    <_>
      <rect>
        13 4 1 5</rect></_>
    <_>
      <rect>
        1 8 1 5</rect></_>
    <_>
      <rect>
        13 8 1 5</rect></_>
    <_>
      <rect>
        12 9 1 5</rect></_>
    <_>
      <rect>
        13 11 1 5</rect></_>
    <_>
      <rect>
        0 12 1 5</rect></_>
    <_>
      <rect>
        13 12 1 5</rect></_>
    <_>
      <rect>
        5 20 1 5</rect></_>
    <_>
      <rect>
        2 21 1 5</rect></_>
    <_>
      <rect>
        9 21 1 5</rect></_>
    <_>
      <rect>
        11 21 1 5</rect></_>
    <_>
      <rect>
        4 22 1 5</rect></_>
    <_>
      <rect>
        10 22 1 5</rect></_>
    <_>
      <rect>
        13 22 1 5</rect></_>
    <_>
      <rect>
        0 23 1 5</rect></_>
    <_>
      <rect>
        11 23 1 5</rect></_>
    <_>
      <rect>
        13 23 1 5</rect></_>
    <_>
      <rect>
        0 7 1 6</rect></_>
    <_>
      <rect>
        13 9 1 6</rect></_>
    <_>
      <rect>
        2 10 1 6</rect></_>
    <_>
      <rect>
        1 12 1 6</rect></_>
    <_>
      <rect>
        5 14 1 6</rect></_>
    <_>
      <rect>
        8 14 1 6</rect></_>
    <_>
      <rect>
        2 22 1 6</rect></_>
    <_>
      <rect>
        0 9 1 7</rect></_>
    <_>
      <rect>
        4 10 1 7</rect></_>
    <_>
      <rect>
        3 7 1 8</rect></_>
    <_>
      <rect>
        9 7 1 8</rect></_>
    <_>
      <rect>
        9 8 1 8</rect></_>
    <_>
      <rect>
        5 11 1 8</rect></_>
    <_>
      <rect>
        10 11 1 8</rect></_>
    <_>
      <rect>
        4 12 1 8</rect></_>
    <_>
      <rect>
        9 12 1 8</rect></_>
    <_>
      <rect>
        4 14 1 8</rect></_>
    <_>
      <rect>
        0 15 1 8</rect></_>
    <_>
      <rect>
        5 6 1 9</rect></_>
    <_>
      <rect>
        4 9 1 9</rect></_>
    <_>
      <rect>
        9 11 1 9</rect></_>
    <_>
      <rect>
        0 13 1 9</rect></_>
    <_>
      <rect>
        3 9 1 10</rect></_>
    <_>
      <rect>
        10 9 1 10</rect></_>
    <_>
      <rect>
        0 0 2 1</rect></_>
    <_>
      <rect>
        2 0 2 1</rect></_>
    <_>
      <rect>
        3 0 2 1</rect></_>
    <_>
      <rect>
        4 0 2 1</rect></_>
    <_>
      <rect>
        6 0 2 1</rect></_>
    <_>
      <rect>
        7 0 2 1</rect></_>
    <_>
      <rect>
        8 0 2 1</rect></_>
    <_>
      <rect>
        10 0 2 1</rect></_>
    <_>
      <rect>
        8 1 2 1</rect></_>
    <_>
      <rect>
        3 2 2 1</rect></_>
    <_>
      <rect>
        7 2 2 1</rect></_>
    <_>
      <rect>
        6 3 2 1</rect></_>
    <_>
      <rect>
        4 4 2 1</rect></_>
    <_>
      <rect>
        8 35 2 1</rect></_>
    <_>
      <rect>
        2 36 2 1</rect></_>
    <_>
      <rect>
        6 36 2 1</rect></_>
    <_>
      <rect>
        0 37 2 1</rect></_>
    <_>
      <rect>
        8 37 2 1</rect></_>
    <_>
      <rect>
        0 0 2 2</rect></_>
    <_>
      <rect>
        1 0 2 2</rect></_>
    <_>
      <rect>
        6 0 2 2</rect></_>
    <_>
      <rect>
        9 0 2 2</rect></_>
    <_>
      <rect>
        4 2 2 2</rect></_>
    <_>
      <rect>
        5 2 2 2</rect></_>
    <_>
      <rect>
        6 2 2 2</rect></_>
    <_>
      <rect>
        7 2 2 2</rect></_>
    <_>
      <rect>
        0 7 2 2</rect></_>
    <_>
      <rect>
        5 10 2 2</rect></_>
    <_>
      <rect>
        1 13 2 2</rect></_>
    <_>
      <rect>
        10 14 2 2</rect></_>
    <_>
      <rect>
        0 16 2 2</rect></_>
    <_>
      <rect>
        10 17 2 2</rect></_>
    <_>
      <rect>
        5 19 2 2</rect></_>
    <_>
      <rect>
        5 27 2 2</rect></_>
    <_>
      <rect>
        5 30 2 2</rect></_>
    <_>
      <rect>
        6 32 2 2</rect></_>
    <_>
      <rect>
        6 33 2 2</rect></_>
    <_>
      <rect>
        1 34 2 2</rect></_>
    <_>
      <rect>
        2 34 2 2</rect></_>
    <_>
      <rect>
        4 34 2 2</rect></_>
    <_>
      <rect>
        5 34 2 2</rect></_>
    <_>
      <rect>
        7 34 2 2</rect></_>
    <_>
      <rect>
        8 34 2 2</rect></_>
    <_>
      <rect>
        1 1 2 3</rect></_>
    <_>
      <rect>
        3 1 2 3</rect></_>
    <_>
      <rect>
        4 1 2 3</rect></_>
    <_>
      <rect>
        7 1 2 3</rect></_>
    <_>
      <rect>
        3 2 2 3</rect></_>
    <_>
      <rect>
        0 3 2 3</rect></_>
    <_>
      <rect>
        10 3 2 3</rect></_>
    <_>
      <rect>
        0 4 2 3</rect></_>
    <_>
      <rect>
        7 4 2 3</rect></_>
    <_>
      <rect>
        9 4 2 3</rect></_>
    <_>
      <rect>
        10 11 2 3</rect></_>
    <_>
      <rect>
        0 12 2 3</rect></_>
    <_>
      <rect>
        6 24 2 3</rect></_>
    <_>
      <rect>
        3 26 2 3</rect></_>
    <_>
      <rect>
        7 26 2 3</rect></_>
    <_>
      <rect>
        3 31 2 3</rect></_>
    <_>
      <rect>
        4 31 2 3</rect></_>
    <_>
      <rect>
        5 31 2 3</rect></_>
    <_>
      <rect>
        10 31 2 3</rect></_>
    <_>
      <rect>
        5 0 2 4</rect></_>
    <_>
      <rect>
        5 1 2 4</rect></_>
    <_>
      <rect>
        9 1 2 4</rect></_>
    <_>
      <rect>
        2 3 2 4</rect></_>
    <_>
      <rect>
        9 4 2 4</rect></_>
    <_>
      <rect>
        10 11 2 4</rect></_>
    <_>
      <rect>
        0 13 2 4</rect></_>
    <_>
      <rect>
        5 16 2 4</rect></_>
    <_>
      <rect>
        5 18 2 4</rect></_>
    <_>
      <rect>
        2 22 2 4</rect></_>
    <_>
      <rect>
        3 22 2 4</rect></_>
    <_>
      <rect>
        8 22 2 4</rect></_>
    <_>
      <rect>
        5 24 2 4</rect></_>
    <_>
      <rect>
        2 26 2 4</rect></_>
    <_>
      <rect>
        6 26 2 4</rect></_>
    <_>
      <rect>
        4 27 2 4</rect></_>
    <_>
      <rect>
        5 27 2 4</rect></_>
    <_>
      <rect>
        1 28 2 4</rect></_>
    <_>
      <rect>
        3 28 2 4</rect></_>
    <_>
      <rect>
        0 1 2 5</rect></_>
    <_>
      <rect>
        10 12 2 5</rect></_>
    <_>
      <rect>
        5 14 2 5</rect></_>
    <_>
      <rect>
        6 14 2 5</rect></_>
    <_>
      <rect>
        5 19 2 5</rect></_>
    <_>
      <rect>
        9 21 2 5</rect></_>
    <_>
      <rect>
        0 24 2 5</rect></_>
    <_>
      <rect>
        2 25 2 5</rect></_>
    <_>
      <rect>
        6 25 2 5</rect></_>
    <_>
      <rect>
        7 25 2 5</rect></_>
    <_>
      <rect>
        8 25 2 5</rect></_>
    <_>
      <rect>
        1 0 2 6</rect></_>
    <_>
      <rect>
        8 0 2 6</rect></_>
    <_>
      <rect>
        9 0 2 6</rect></_>
    <_>
      <rect>
        10 0 2 6</rect></_>
    <_>
      <rect>
        0 1 2 6</rect></_>
    <_>
      <rect>
        2 1 2 6</rect></_>
    <_>
      <rect>
        0 9 2 6</rect></_>
    <_>
      <rect>
        10 11 2 6</rect></_>
    <_>
      <rect>
        7 12 2 6</rect></_>
    <_>
      <rect>
        9 12 2 6</rect></_>
    <_>
      <rect>
        6 17 2 6</rect></_>
    <_>
      <rect>
        2 19 2 6</rect></_>
    <_>
      <rect>
        7 21 2 6</rect></_>
    <_>
      <rect>
        3 22 2 6</rect></_>
    <_>
      <rect>
        8 22 2 6</rect></_>
    <_>
      <rect>
        9 22 2 6</rect></_>
    <_>
      <rect>
        10 22 2 6</rect></_>
    <_>
      <rect>
        0 0 2 7</rect></_>
    <_>
      <rect>
        2 7 2 7</rect></_>
    <_>
      <rect>
        10 9 2 7</rect></_>
    <_>
      <rect>
        5 11 2 7</rect></_>
    <_>
      <rect>
        7 12 2 7</rect></_>
    <_>
      <rect>
        5 13 2 7</rect></_>
    <_>
      <rect>
        1 19 2 7</rect></_>
    <_>
      <rect>
        1 10 2 8</rect></_>
    <_>
      <rect>
        7 0 2 9</rect></_>
    <_>
      <rect>
        4 6 2 9</rect></_>
    <_>
      <rect>
        1 9 2 9</rect></_>
    <_>
      <rect>
        9 9 2 9</rect></_>
    <_>
      <rect>
        0 10 2 9</rect></_>
    <_>
      <rect>
        7 10 2 9</rect></_>
    <_>
      <rect>
        10 12 2 9</rect></_>
    <_>
      <rect>
        10 13 2 9</rect></_>
    <_>
      <rect>
        2 7 2 10</rect></_>
    <_>
      <rect>
        4 7 2 10</rect></_>
    <_>
      <rect>
        8 7 2 10</rect></_>
    <_>
      <rect>
        3 8 2 10</rect></_>
    <_>
      <rect>
        5 9 2 10</rect></_>
    <_>
      <rect>
        7 10 2 10</rect></_>
    <_>
      <rect>
        1 1 2 11</rect></_>
    <_>
      <rect>
        2 1 2 12</rect></_>
    <_>
      <rect>
        0 2 2 12</rect></_>
    <_>
      <rect>
        3 4 2 12</rect></_>
    <_>
      <rect>
        9 0 2 13</rect></_>
    <_>
      <rect>
        0 0 3 1</rect></_>
    <_>
      <rect>
        3 0 3 1</rect></_>
    <_>
      <rect>
        4 0 3 1</rect></_>
    <_>
      <rect>
        7 0 3 1</rect></_>
    <_>
      <rect>
        1 1 3 1</rect></_>
    <_>
      <rect>
        4 1 3 1</rect></_>
    <_>
      <rect>
        0 37 3 1</rect></_>
    <_>
      <rect>
        3 37 3 1</rect></_>
    <_>
      <rect>
        4 37 3 1</rect></_>
    <_>
      <rect>
        7 37 3 1</rect></_>
    <_>
      <rect>
        0 0 3 2</rect></_>
    <_>
      <rect>
        7 0 3 2</rect></_>
    <_>
      <rect>
        0 4 3 2</rect></_>
    <_>
      <rect>
        7 14 3 2</rect></_>
    <_>
      <rect>
        3 34 3 2</rect></_>
    <_>
      <rect>
        4 34 3 2</rect></_>
    <_>
      <rect>
        5 3 3 3</rect></_>
    <_>
      <rect>
        0 9 3 3</rect></_>
    <_>
      <rect>
        7 31 3 3</rect></_>
    <_>
      <rect>
        3 0 3 4</rect></_>
    <_>
      <rect>
        0 1 3 4</rect></_>
    <_>
      <rect>
        6 1 3 4</rect></_>
    <_>
      <rect>
        7 2 3 4</rect></_>
    <_>
      <rect>
        0 3 3 4</rect></_>
    <_>
      <rect>
        4 7 3 4</rect></_>
    <_>
      <rect>
        3 28 3 4</rect></_>
    <_>
      <rect>
        3 4 3 5</rect></_>
    <_>
      <rect>
        0 11 3 5</rect></_>
    <_>
      <rect>
        0 12 3 5</rect></_>
    <_>
      <rect>
        3 20 3 5</rect></_>
    <_>
      <rect>
        4 24 3 5</rect></_>
    <_>
      <rect>
        7 0 3 6</rect></_>
    <_>
      <rect>
        7 11 3 6</rect></_>
    <_>
      <rect>
        0 22 3 6</rect></_>
    <_>
      <rect>
        3 22 3 6</rect></_>
    <_>
      <rect>
        7 7 3 7</rect></_>
    <_>
      <rect>
        7 8 3 7</rect></_>
    <_>
      <rect>
        0 13 3 7</rect></_>
    <_>
      <rect>
        0 19 3 7</rect></_>
    <_>
      <rect>
        7 16 3 8</rect></_>
    <_>
      <rect>
        4 13 3 9</rect></_>
    <_>
      <rect>
        0 10 3 10</rect></_>
    <_>
      <rect>
        7 10 3 10</rect></_>
    <_>
      <rect>
        3 1 3 11</rect></_>
    <_>
      <rect>
        4 7 3 11</rect></_>
    <_>
      <rect>
        0 0 3 12</rect></_>
    <_>
      <rect>
        7 0 3 12</rect></_>
    <_>
      <rect>
        0 3 3 12</rect></_>
    <_>
      <rect>
        7 3 3 12</rect></_>
    <_>
      <rect>
        4 4 3 12</rect></_>
    <_>
      <rect>
        4 0 3 13</rect></_>
    <_>
      <rect>
        0 0 4 1</rect></_>
    <_>
      <rect>
        2 0 4 1</rect></_>
    <_>
      <rect>
        2 3 4 1</rect></_>
    <_>
      <rect>
        4 0 4 2</rect></_>
    <_>
      <rect>
        2 1 4 3</rect></_>
    <_>
      <rect>
        1 4 4 3</rect></_>
    <_>
      <rect>
        3 0 4 4</rect></_>
    <_>
      <rect>
        0 0 4 6</rect></_>
    <_>
      <rect>
        0 0 4 7</rect></_>
    <_>
      <rect>
        2 4 4 7</rect></_>
    <_>
      <rect>
        1 5 4 7</rect></_>
    <_>
      <rect>
        1 12 4 9</rect></_>
    <_>
      <rect>
        0 2 4 11</rect></_>
    <_>
      <rect>
        0 5 4 11</rect></_>
    <_>
      <rect>
        1 0 4 12</rect></_>
    <_>
      <rect>
        4 1 4 12</rect></_>
    <_>
      <rect>
        4 3 4 12</rect></_>
    <_>
      <rect>
        0 0 4 13</rect></_>
    <_>
      <rect>
        4 0 4 13</rect></_>
    <_>
      <rect>
        4 1 4 13</rect></_>
    <_>
      <rect>
        1 0 5 1</rect></_>
    <_>
      <rect>
        0 1 5 1</rect></_>
    <_>
      <rect>
        1 1 5 1</rect></_>
    <_>
      <rect>
        0 2 5 1</rect></_>
    <_>
      <rect>
        1 2 5 1</rect></_>
    <_>
      <rect>
        0 37 5 1</rect></_>
    <_>
      <rect>
        1 37 5 1</rect></_>
    <_>
      <rect>
        0 0 5 2</rect></_>
    <_>
      <rect>
        1 34 5 2</rect></_>
    <_>
      <rect>
        1 1 5 6</rect></_>
    <_>
      <rect>
        0 0 5 7</rect></_>
    <_>
      <rect>
        0 13 5 9</rect></_>
    <_>
      <rect>
        1 10 5 10</rect></_>
    <_>
      <rect>
        1 0 5 11</rect></_>
    <_>
      <rect>
        0 0 5 13</rect></_>
    <_>
      <rect>
        1 0 5 13</rect></_>
    <_>
      <rect>
        0 1 5 13</rect></_>
  </features>
</cascade>
</opencv_storage>
